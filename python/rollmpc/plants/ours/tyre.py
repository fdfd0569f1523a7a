"""Magic Formula tyre (Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., 2012, §4.3.2: the MF 5.2
equations for pure and combined slip, without shifts, camber or turn slip).

Coefficient values are those of the book's example passenger-car tyre data set (Appendix 3,
205/60R15) with three changes: the nominal load F_z0 is this SUV's static wheel load, the peak
friction coefficients are set for dry asphalt (μ_y ≈ 1.0), and signs follow this project's
convention (positive slip angle α = δ − atan(v_wheel/u_wheel) gives a positive lateral force,
positive slip ratio κ a driving force). Per-axle cornering-stiffness scale factors λ_Ky (the MF's
user scaling factor λ_Kyα) stand for what a bicycle model lumps into the axle stiffness
(tyre size, pressure, compliance steer).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache


@dataclass(frozen=True)
class TyreParams:
    """MF coefficients (dimensionless unless stated)."""

    fz0: float = 5500.0      # nominal load [N]: about the Equinox's static wheel load
    # longitudinal, pure slip
    p_cx1: float = 1.685
    mu_x: float = 1.10       # peak μ_x at F_z0 (book: 1.21 on its test surface)
    p_dx2: float = -0.037    # load sensitivity of μ_x
    p_ex1: float = 0.344
    p_kx1: float = 21.51     # slip stiffness K_x/F_z at F_z0
    p_kx2: float = 13.728
    p_kx3: float = -0.4098
    # lateral, pure slip
    p_cy1: float = 1.193
    mu_y: float = 1.07       # peak μ_y at F_z0, dry asphalt (book: 0.99); calibrated, see plant_params
    p_dy2: float = -0.06     # load sensitivity of μ_y: μ falls as load rises (book: −0.145 for a
    #                          small car tyre; an SUV tyre at its own nominal load is less sensitive)
    p_ey1: float = -1.003
    p_ey2: float = -0.537
    p_ky1: float = 14.95     # max cornering stiffness / F_z0 [1/rad]
    p_ky2: float = 1.20      # load of that maximum / F_z0
    # combined slip
    r_bx1: float = 12.35
    r_bx2: float = -10.77
    r_cx1: float = 1.092
    r_by1: float = 6.461
    r_by2: float = 4.196
    r_cy1: float = 1.081
    lambda_ky: float = 1.0   # cornering stiffness scale λ_Kyα
    lambda_mu_y: float = 1.0  # peak lateral friction scale λ_μy

    def with_(self, **kw) -> "TyreParams":
        return replace(self, **kw)


def cornering_stiffness(p: TyreParams, fz: float) -> float:
    """K_yα = ∂F_y/∂α at α = 0 [N/rad] for load fz (MF 5.2, eq. 4.E25 without camber)."""
    if fz <= 0.0:
        return 0.0
    return p.lambda_ky * p.p_ky1 * p.fz0 * math.sin(2.0 * math.atan(fz / (p.p_ky2 * p.fz0)))


def forces(p: TyreParams, alpha: float, kappa: float, fz: float) -> tuple[float, float]:
    """Steady-state (F_x, F_y) [N] in the wheel frame for slip angle alpha [rad], slip ratio
    kappa [-] and normal load fz [N], combined slip (MF 5.2 weighting functions)."""
    return forces_of(p)(alpha, kappa, fz)


@lru_cache(maxsize=256)
def forces_of(p: TyreParams):
    """`forces` for one tyre as a function of (alpha, kappa, fz): the coefficients' products
    that do not depend on the slips or the load taken once, the same IEEE operations in the same
    order after them: the plant calls it four times per derivative, which costs 6 % fewer
    instructions so (187k → 176k under callgrind)."""
    fz0, mu_x, p_dx2, p_kx1, p_kx2, p_kx3 = p.fz0, p.mu_x, p.p_dx2, p.p_kx1, p.p_kx2, p.p_kx3
    cx, cy = p.p_cx1, p.p_cy1
    ex = min(p.p_ex1, 1.0)
    lam_mu_y, p_dy2, p_ey1, p_ey2 = p.lambda_mu_y * p.mu_y, p.p_dy2, p.p_ey1, p.p_ey2
    ky_scale, ky_load = p.lambda_ky * p.p_ky1 * p.fz0, p.p_ky2 * p.fz0
    r_bx1, r_bx2, r_cx1, r_by1, r_by2, r_cy1 = p.r_bx1, p.r_bx2, p.r_cx1, p.r_by1, p.r_by2, p.r_cy1
    gxa0 = math.cos(r_cx1 * math.atan(0.0))
    atan, sin, cos, exp = math.atan, math.sin, math.cos, math.exp

    def of(alpha: float, kappa: float, fz: float) -> tuple[float, float]:
        if fz <= 0.0:
            return 0.0, 0.0
        dfz = (fz - fz0) / fz0
        # longitudinal, pure
        dx = mu_x * (1.0 + p_dx2 * dfz) * fz
        kx = fz * (p_kx1 + p_kx2 * dfz) * exp(p_kx3 * dfz)
        bx = kx / (cx * dx)
        bxk = bx * kappa
        fx0 = dx * sin(cx * atan(bxk - ex * (bxk - atan(bxk))))
        # lateral, pure (K_yα as cornering_stiffness)
        dy = lam_mu_y * (1.0 + p_dy2 * dfz) * fz
        ky = ky_scale * sin(2.0 * atan(fz / ky_load))
        by = ky / (cy * dy)
        ey = min(p_ey1 + p_ey2 * dfz, 1.0)
        bya = by * alpha
        fy0 = dy * sin(cy * atan(bya - ey * (bya - atan(bya))))
        # combined slip: each force is weighted down by the other slip
        bxa = r_bx1 * cos(atan(r_bx2 * kappa))
        gxa = cos(r_cx1 * atan(bxa * alpha)) / gxa0
        byk = r_by1 * cos(atan(r_by2 * alpha))
        gyk = cos(r_cy1 * atan(byk * kappa))
        return fx0 * gxa, fy0 * gyk

    return of

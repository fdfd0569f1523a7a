"""The paper's cases: ``rollmpc demo|sism|fishhook|nhtsa|dlc|flick``."""
from __future__ import annotations

import json
import sys
import time

from rollmpc.studies import experiments as ex
from rollmpc.studies.maneuvers import DEG
from rollmpc.cli.common import _clean, _done, _out_dir, _params, _progress, _run_line, _sensors, _slip, _swa, _write_provenance, _write_run


def cmd_sism(args) -> int:
    params = _params(args)
    out = _out_dir(args.out, "out/sism")
    res = ex.sism(h_cg=args.h_cg or ex.SIM_HCG, seed=args.seed, params=params)
    res.left.to_csv(out / "sism_left.csv")
    res.right.to_csv(out / "sism_right.csv")
    args.provenance.setups.update(sism_left=res.left.setup, sism_right=res.right.setup)
    from rollmpc.report import plot_sism
    plot_sism(res, out / "sism.png")
    kf = res.key_figures()
    (out / "sism.json").write_text(json.dumps(_clean(kf), indent=1))
    return _done(args, kf, [f"SWA_0.3g left {kf['swa_03g_left_deg']:.2f} deg, right {kf['swa_03g_right_deg']:.2f} deg, "
                     f"average {kf['swa_03g_deg']:.2f} deg (paper 26.76 / 26.51); fishhook amplitude "
                     f"{kf['swa_fishhook_deg']:.1f} deg", f"wrote {out}"], out)


def cmd_fishhook(args) -> int:
    params = _params(args)
    # the slip control's settings checked before the output folder is made (a bad --slip writes nothing)
    slip = _slip(args)
    out = _out_dir(args.out, "out/fishhook")
    swa = _swa(args, params)
    d = 1 if args.direction == "left" else -1
    run = ex.fishhook(args.speed_mph, 6.5 * swa, d, args.controller, args.h_cg or ex.SIM_HCG, args.seed,
                      sensors=_sensors(args), params=params, **slip)
    stem = f"fishhook_{args.speed_mph:g}mph_{args.direction}_{'on' if args.controller else 'off'}"
    kf = _write_run(args, run, out, stem)
    kf["swa_fishhook_deg"] = 6.5 * swa / DEG
    return _done(args, kf, [f"fishhook {args.speed_mph:g} mph {args.direction}, controller {'on' if args.controller else 'off'}: "
                     + _run_line(kf), f"wrote {out / stem}.csv/.png"], out)


def cmd_nhtsa(args) -> int:
    params = _params(args)
    # the slip control's settings checked before the output folder is made (a bad --slip writes nothing)
    slip = _slip(args)
    out = _out_dir(args.out, "out/nhtsa")
    swa = _swa(args, params)
    speeds = (35.0, 40.0, 45.0, 47.5, 50.0)
    runs = []
    log = out / "runs.jsonl"
    log.write_text("")
    bar = _progress("nhtsa", 2 * len(speeds), False)
    try:
        for mph in speeds:
            for direction, d in (("left", 1), ("right", -1)):
                run = ex.fishhook(mph, 6.5 * swa, d, args.controller, args.h_cg or ex.SIM_HCG, args.seed,
                                  sensors=_sensors(args), params=params, **slip)
                stem = f"fishhook_{mph:g}mph_{direction}_{'on' if args.controller else 'off'}"
                kf = _clean(_write_run(args, run, out, stem))
                kf.update(speed_mph=mph, direction=direction, controller=args.controller)
                runs.append(kf)
                with open(log, "a") as fh:
                    fh.write(json.dumps(kf) + "\n")
                if bar is not None:
                    bar.update(1)
    except KeyboardInterrupt:
        print(f"rollmpc: interrupted; {len(runs)} finished runs kept in {out}", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    res = {"swa_fishhook_deg": 6.5 * swa / DEG, "runs": runs}
    (out / "nhtsa.json").write_text(json.dumps(res, indent=1))
    lines = [f"fishhook amplitude {6.5 * swa / DEG:.1f} deg, controller {'on' if args.controller else 'off'}"]
    for r in runs:
        lines.append(f"  {r['speed_mph']:4g} mph {r['direction']:>5}: two-inch lift {'YES' if r['two_inch_lift'] else 'no '}"
                     f"  rolled over {'YES' if r['rolled_over'] else 'no '}  peak |RI| {r['peak_abs_ri_true']:.3f}"
                     f"  peak roll {r['peak_abs_roll_deg']:5.1f} deg")
    return _done(args, res, lines + [f"wrote {out}"], out)


def cmd_dlc(args) -> int:
    params = _params(args)
    # the slip control's settings checked before the output folder is made (a bad --slip writes nothing)
    slip = _slip(args)
    out = _out_dir(args.out, "out/dlc")
    run = ex.double_lane_change(args.speed_kmh, args.controller, args.h_cg or ex.EXP_HCG, args.seed,
                                       sensors=_sensors(args), params=params, **slip)
    stem = f"dlc_{args.speed_kmh:g}kmh_{'on' if args.controller else 'off'}"
    kf = _write_run(args, run, out, stem)
    return _done(args, kf, [f"double lane change {args.speed_kmh:g} km/h, controller {'on' if args.controller else 'off'}: "
                     + _run_line(kf) + f", cone hits {run.cone_hits}", f"wrote {out / stem}.csv/.png"], out)


def cmd_flick(args) -> int:
    params = _params(args)
    # the slip control's settings checked before the output folder is made (a bad --slip writes nothing)
    slip = _slip(args)
    out = _out_dir(args.out, "out/flick")
    run = ex.flick(args.speed_kmh, args.controller, args.h_cg or ex.EXP_HCG, args.seed, sensors=_sensors(args),
                   params=params, **slip)
    stem = f"flick_{args.speed_kmh:g}kmh_{'on' if args.controller else 'off'}"
    kf = _write_run(args, run, out, stem)
    return _done(args, kf, [f"flick {args.speed_kmh:g} km/h, controller {'on' if args.controller else 'off'}: " + _run_line(kf),
                     f"wrote {out / stem}.csv/.png"], out)


def cmd_demo(args) -> int:
    from rollmpc.report import write_report
    params = _params(args)
    # the slip control's settings checked before the output folder is made (a bad --slip writes nothing)
    slip = _slip(args)
    out = _out_dir(args.out, "out/demo")
    t0 = time.perf_counter()
    bar = _progress("demo", 10, False)
    step = (lambda: bar.update(1)) if bar is not None else (lambda: None)
    sres = ex.sism(seed=args.seed, params=params)
    step()
    pairs = {}
    sens = _sensors(args)
    fh = [ex.fishhook(50.0, 6.5 * sres.swa, 1, c, seed=args.seed, sensors=sens, params=params, **slip)
          for c in (False, True)]
    step(); step()
    dl = [ex.double_lane_change(controller=c, seed=args.seed, sensors=sens, params=params, **slip)
          for c in (False, True)]
    step(); step()
    fl = [ex.flick(controller=c, seed=args.seed, sensors=sens, params=params, **slip) for c in (False, True)]
    step(); step()
    # beside what cars ship: the production-style roll stability control on the same runs
    from rollmpc.loop.rsc import RscParams
    rsc = [ex.fishhook(50.0, 6.5 * sres.swa, 1, True, seed=args.seed, sensors=sens, params=params, rsc=RscParams(),
                       **slip),
           ex.double_lane_change(controller=True, seed=args.seed, sensors=sens, params=params, rsc=RscParams(), **slip),
           ex.flick(controller=True, seed=args.seed, sensors=sens, params=params, rsc=RscParams(), **slip)]
    step(); step(); step()
    baselines = {}
    for (name, runs, hcg), base in zip((("fishhook 50 mph", fh, ex.SIM_HCG), ("double lane change 55 km/h", dl, ex.EXP_HCG),
                                        ("flick 45 km/h", fl, ex.EXP_HCG)), rsc):
        if "plant" in params:
            hcg = getattr(params["plant"], "h_cg", None) or params["plant"].prediction_params().h_cg
        key = f"{name} (C.G. {hcg:.3f} m, RI_max {runs[1].ri_max:.2f})"
        pairs[key], baselines[key] = runs, base
    if bar is not None:
        bar.close()
    path = write_report(out, sres, pairs, time.perf_counter() - t0, baselines)
    figures = {name: {("on" if r.controller else "off"): _clean(r.key_figures()) for r in runs}
               for name, runs in pairs.items()}
    for name, r in baselines.items():
        figures[name]["rsc"] = _clean(r.key_figures())
    figures["sism"] = _clean(sres.key_figures())
    (out / "demo.json").write_text(json.dumps(figures, indent=1))
    for name, runs in pairs.items():
        for r in runs:
            args.provenance.setups[f"{name}, controller {'on' if r.controller else 'off'}"] = r.setup
        args.provenance.setups[f"{name}, rsc"] = baselines[name].setup
    lines = [f"SWA_0.3g {sres.swa / DEG:.2f} deg (paper 26.6), fishhook amplitude {6.5 * sres.swa / DEG:.1f} deg"]
    for name, (off, on) in pairs.items():
        a, b = off.key_figures(), on.key_figures()
        lines.append(f"{name}: peak |RI| off {a['peak_abs_ri_true']:.3f} / on {b['peak_abs_ri_true']:.3f} "
                     f"(rsc {baselines[name].key_figures()['peak_abs_ri_true']:.3f}); "
                     f"rolled over off {'yes' if a['rolled_over'] else 'no'} / on {'yes' if b['rolled_over'] else 'no'}; "
                     f"peak roll off {a['peak_abs_roll_deg']:.1f} / on {b['peak_abs_roll_deg']:.1f} deg")
    lines.append(f"report: {path}")
    if args.json:
        print(json.dumps(figures))
    else:
        print("\n".join(lines))
    _write_provenance(out, args)
    return 0

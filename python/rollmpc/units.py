"""The package's units and constants, defined once. Everything inside is SI (m, s, kg, N, N·m,
rad); these convert at the edges (maneuver definitions in degrees and mph, reports in degrees).

``DEG_TO_RAD`` multiplies degrees into radians, ``RAD_TO_DEG`` radians into degrees: the names
say the direction (``maneuvers.DEG``, the older spelling, is ``DEG_TO_RAD``)."""
import math

G = 9.81                     # gravitational acceleration [m/s²], as rollcore's params::G
DEG_TO_RAD = math.pi / 180.0
RAD_TO_DEG = 180.0 / math.pi
MPH = 0.44704                # m/s per mph
KMH = 1.0 / 3.6              # m/s per km/h
TWO_INCH = 0.0508            # the NHTSA wheel-lift criterion [m]

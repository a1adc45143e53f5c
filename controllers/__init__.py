"""Controllers: the per-DoF cascade pose -> twist -> wrench -> thrusters (Fig. 3), the approach laws
(eqs. 5-6) and the arm's resolved-rate control (eq. 16)."""

if __name__ != "iauv.controllers":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.controllers, not {__name__}")

"""Reusable behaviours of the docking and intervention procedure (Palomeras et al., IROS 2014, secs. IV-VII).
Behaviours decide; the estimators, perception and controllers compute, reached through
:mod:`vehicles.hal`."""

if __name__ != "iauv.behaviours":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.behaviours, not {__name__}")

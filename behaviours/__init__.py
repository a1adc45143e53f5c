"""Reusable behaviours of the docking and intervention procedure (Palomeras et al., IROS 2014, secs. IV-VII).
Behaviours decide; the estimators, perception and controllers compute, reached through
:mod:`vehicles.hal`."""

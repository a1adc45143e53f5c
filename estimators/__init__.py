"""Estimators: the paper's EKF-SLAM with the panel as landmark (sec. III), the SVD rigid transform
(eqs. 7-11) and the visual-servo joint offsets of the arm (eqs. 12-14)."""

if __name__ != "iauv.estimators":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.estimators, not {__name__}")

"""Perception: ORB panel detection against a template (sec. III), HSV valve marks with stereo
triangulation (sec. V), ArUco marker pose for the connector and the jaw (secs. V-VI)."""

if __name__ != "iauv.perception":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.perception, not {__name__}")

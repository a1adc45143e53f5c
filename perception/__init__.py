"""Perception: ORB panel detection against a template (sec. III), HSV valve marks with stereo
triangulation (sec. V), ArUco marker pose for the connector and the jaw (secs. V-VI)."""

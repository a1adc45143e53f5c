"""The stub vehicle: a seeded, deterministic, fixed-step simulation of a Girona 500 I-AUV in a tank with
the subsea panel."""

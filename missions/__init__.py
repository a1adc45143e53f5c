"""The bundled missions: `dock.yaml`, `triton.yaml` and the subtree library `lib/` they include."""

if __name__ != "iauv.missions":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.missions, not {__name__}")

"""The mission executive: YAML mission files, validated by pydantic models, built into py-trees trees and
ticked against a clock; the ``iauv`` command line."""

if __name__ != "iauv.executive":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.executive, not {__name__}")

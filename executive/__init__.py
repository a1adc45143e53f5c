"""The mission executive: YAML mission files, validated by pydantic models, built into py-trees trees and
ticked against a clock; the ``iauv`` command line."""

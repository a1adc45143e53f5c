"""iauv: behaviour-tree missions for intervention AUVs.

The shared core lives here: the error family for bad user input (:mod:`iauv.errors`), YAML loading that
remembers where every value came from (:mod:`iauv.yamlsrc`), and the rigid-body geometry every layer uses
(:mod:`iauv.geometry`). The layers themselves are the top-level packages ``vehicles``, ``controllers``,
``estimators``, ``perception``, ``behaviours`` and ``executive``; ``docs/architecture.md`` shows how they
fit together.

Reference: N. Palomeras et al., "I-AUV Docking and Intervention in a Subsea Panel", IROS 2014.
"""

__version__ = "0.1.0"

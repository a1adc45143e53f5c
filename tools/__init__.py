"""The tools around the executive: the ``iauv`` command line, run assembly, recording and replay, Monte
Carlo campaigns, plots, fault injection and the pytest plugin. Nothing below this layer imports it."""

if __name__ != "iauv.tools":  # a bare folder name: a second copy
    raise ImportError(f"import iauv.tools, not {__name__}")

"""The limits every input file is held to, checked before the work they bound is done.

A mission, scenario or configuration file is untrusted input: a few kilobytes of YAML can ask for
gigabytes (an alias bomb, subtrees that each call the next twice) or for a recursion deeper than Python's
stack. Each limit below is checked *before* the expensive step, and breaking one is an ordinary located
:class:`iauv.errors.InputError` (exit 2 on the command line)::

    big.yaml:1:1: the file is 52428800 bytes; files are limited to 1048576 bytes
    bomb.yaml:9:8: YAML expands to more than 100000 nodes (aliases included)
    deep.yaml:3:5: the mission tree expands to more than 20000 nodes after subtree calls

The numbers are documented in ``docs/missions.md`` ("Limits"). They are generous for hand-written files
(the bundled TRITON mission expands to about 140 nodes, its largest file is 6 KB) and small enough that
loading stays within seconds and tens of megabytes.
"""

from __future__ import annotations

#: Largest file read (bytes): mission, library, scenario and configuration files alike.
MAX_FILE_BYTES = 1 << 20
#: Deepest nesting of YAML mappings and sequences in one file.
MAX_YAML_DEPTH = 200
#: Most alias references (``*name``) in one file; merge keys (``<<: *base``) count too.
MAX_YAML_ALIASES = 1000
#: Most YAML nodes (scalars, mappings, sequences) in one file once every alias is expanded.
MAX_YAML_NODES = 100_000
#: Most files read for one mission: the mission itself and everything it includes.
MAX_INCLUDES = 64
#: Most nodes of a mission tree once every subtree call is expanded (counted before expanding).
MAX_TREE_NODES = 20_000
#: Deepest nesting of a mission tree once subtree calls are expanded (a node inside a call inside ...).
MAX_TREE_DEPTH = 64
#: Most subtree calls nested in one another (a call in a subtree called from a subtree ...).
MAX_CALL_DEPTH = 32
#: Most errors ``iauv check`` reports for one file before it stops looking.
MAX_REPORTED_ERRORS = 20
#: Largest log (MCAP) file replayed, plotted or verified (bytes).
MAX_LOG_BYTES = 4 << 30
#: Largest message of a log's replay channels read back (bytes): the tree of the largest mission allowed
#: (MAX_TREE_NODES) is about 4.5 MB, a tick message of TRITON under 10 kB; a bigger one is refused before
#: its JSON is parsed (a crafted 200 MB message took 6 GB to parse).
MAX_LOG_MESSAGE_BYTES = 8 << 20
#: Failures a run's report keeps (the runner's own, which end the run, always): a tree that fails
#: thousands of nodes a tick (a parallel of retries around failing leaves) would otherwise fill memory for
#: as long as it runs; the rest are counted (``failures_dropped`` in the summary).
MAX_REPORTED_FAILURES = 10_000

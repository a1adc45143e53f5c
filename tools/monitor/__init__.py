"""Watch a mission tree run: a local web page (live or replaying a log) and the terminal's live tree.

::

    iauv run missions/dock.yaml --monitor 8765      # open http://127.0.0.1:8765/ while it runs
    iauv run missions/dock.yaml --monitor --paused  # a free port; the run waits for the page's Resume
    iauv monitor run.mcap --port 8765               # replay a recorded run with a time slider

The page is served by iauv itself (:mod:`iauv.tools.monitor.server`, the standard library's threaded HTTP
server with a Server-Sent-Events stream), bound to 127.0.0.1 unless told otherwise; its script and style
ship in this package (``static/``), so it needs no internet. What it shows is a *frame*
(:mod:`iauv.tools.monitor.frames`): the status of every node, the active path, the failures on the nodes
that recorded them, the current phase, the blackboard, and a top view of the vehicle's estimate, the mapped
panel and the truth.

- Live (:mod:`iauv.tools.monitor.live`): a runner observer builds frames from outside the tree (it reads
  the nodes' statuses after each tick; nothing is written into the nodes), and a runner gate pauses,
  resumes and single-steps a run from the page.
- Replay (:mod:`iauv.tools.monitor.playback`): the frame at any time of a recorded run, read with the
  replay module's reader and its timeline rule, so the page shows what ``iauv replay --timeline`` prints.
- Terminal (:mod:`iauv.tools.monitor.terminal`): ``iauv run`` in a terminal draws the tree with coloured
  statuses updating in place (``rich``), and ``iauv show --log LOG --at T`` prints it at one time.
"""

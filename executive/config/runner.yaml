# Defaults of the mission runner (executive/runner.py). Command-line options override some of them.
tick_rate_hz: 10.0          # the Girona 500 controller's 10 Hz (docs/parameters.md, "Controller")
timeout_s: 3600.0           # cola2 mission timeout (docs/parameters.md, "Executive and safety thresholds")
on_failure: stop            # this project's choice: stop in place; "surface" asks for an ascent as cola2's ABORT_AND_SURFACE
watchdogs:
  nav_max_age_s: 2.0        # cola2: navigation older than 2 s aborts
                            # (docs/parameters.md, "Executive and safety thresholds")
  max_depth_m: 20.0         # cola2's maximum depth (docs/parameters.md, "Executive and safety thresholds")
  abort_on_fault: true      # this project's choice: a FAULT event (a lost thruster) aborts the mission
cleanup_timeout_s: 30.0     # this project's choice: time allowed to finish try/cleanup branches after the tree stops (a 2 m back-off at 0.1 m/s takes 20 s)
progress_interval_s: 10.0   # this project's choice: one progress line per 10 s of mission time

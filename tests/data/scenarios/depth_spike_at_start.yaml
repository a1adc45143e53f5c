# The depth sensor reads 1 m too deep for the first 5 s: the panel is mapped from the spiked depth. When
# the reading comes back the filter forces it through its gate (a navigation transient) and moves the
# mapped panel with the vehicle (estimators/ekf.yaml, remap_after_transient_rejections); the docking must
# then succeed. Before that, seeds 305 and 308 failed all three attempts with PANEL_LOST: the approach
# went 1 m below the panel, out of the front camera's view.
name: depth_spike_at_start
faults:
  - {kind: depth_spike, at_s: 0.0, duration_s: 5.0, params: {offset_m: 1.0}}

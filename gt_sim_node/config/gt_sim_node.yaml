# Example parameters for gt_sim_node (ros2 run gt_sim_node gt_sim_node --ros-args --params-file ...)
gt_sim_node:
  ros__parameters:
    scenario: ""            # scenario file (TOML); "" = built-in demo scenario
    fault: ""               # "" = as in the scenario; none | f1 | f2 | f3 | f4 (or full names)
    size: -1.0              # fault size, x nominal; -1 = as in the scenario
    inception: -1           # inception sample; -1 = as in the scenario (live change: now)
    ramp: -1                # ramp length [samples]; -1 = as in the scenario
    seed: -1                # -1 = as in the scenario
    speed: 1.0              # 1 = 12.5 Hz of wall time; N > 1 = N x faster, publishing /clock
    publish_clock: false    # also publish /clock at speed 1
    frame_id: "gt"
    exit_on_end: false      # shut down when the scenario's duration is reached
    wait_for_subscribers: 0 # hold the first sample until gt/measurements has this many subscribers

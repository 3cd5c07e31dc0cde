# the first part of the lobby tour of config/experiments.yaml, and back
waypoints: [[3.0, -0.5], [6.5, -0.5], [7.0, 1.0], [6.5, -0.5], [3.0, -0.5]]
exit_when_done: false

# The thesis experiments (thesis chapter 4) as the main job runs them (thesis_experiments).
# Coordinates are in the world's frame (maps/<world>.yaml); the robot starts at (0, 0, 0).
mapping:
  # experiment 1a: a simple area, the elevator lobby (10 x 7 m, two pillars, a bench, a corridor stub)
  lobby:
    # [x, y, look]: at that waypoint the operator turns a full turn in place (looking around, as a
    # careful driver does with the Kinect's 57° view), in the direction of the next turn, so the
    # map sees the pillars, the bench and the walls out of range of the straight legs. Not at the
    # start: the runner anchors the SLAM map in the world by the first recorded pose, and a robot
    # already turning then skews the anchor (2.7° in one run)
    tour: [[3.0, -0.5, 6.283], [6.5, -0.5, 6.283], [7.0, 1.0], [9.5, 1.0, 6.283],
           [7.0, 1.0, -6.283], [7.0, 3.5, 6.283], [3.5, 3.2, 6.283], [0.5, 3.2, 6.283],
           [-1.0, 1.5, 6.283], [0.0, 0.0]]
    tour_timeout: 900
  # experiment 1b: a cluttered room opening onto a corridor. The full turns in the room map the
  # tables, chairs and walls round the start: without them most of the room stayed unknown, and
  # global localisation there had little to go on (the scans of a turn at the start fit the
  # saved map only ~70% at the true pose)
  room_corridor:
    tour: [[2.7, 0.5, 6.283], [2.5, -0.7], [2.5, -2.0], [2.5, -3.2], [7.0, -3.2], [12.5, -3.2], [7.0, -3.1],
           [2.5, -3.2], [2.5, -2.0], [2.5, -0.7], [0.3, 0.4], [-0.6, 0.5, 6.283], [-0.3, 1.8, 6.283],
           [0.0, 0.0]]
    tour_timeout: 1200
navigation:
  # experiments 2 and 3 on the maps saved by experiment 1. Global localisation: the auto_localizer's
  # localize service (turns, a global search of the map, legs while another place fits nearly as
  # well; docs/localization.md), called again once if it refuses
  lobby:
    goals:
      - {name: "east corridor", x: 9.0, y: 1.0, yaw: 0.0}
      - {name: "by the bench", x: 5.5, y: -1.3, yaw: 3.14159}
    # experiment 3: on the way a person steps onto the path 1.2 m ahead of the robot
    obstacle_goal: {name: "past a person", x: 0.5, y: 3.0, yaw: 3.14159}
    goal_timeout: 300
    localize_attempts: 2
  room_corridor:
    goals:
      - {name: "room to corridor", x: 2.5, y: -3.2, yaw: 0.0}
      - {name: "corridor end", x: 12.0, y: -3.2, yaw: 3.14159}
    # experiment 3 on the way back along the corridor
    obstacle_goal: {name: "back past a person", x: 4.0, y: -3.3, yaw: 3.14159}
    goal_timeout: 300
    localize_attempts: 2

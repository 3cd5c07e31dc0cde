#!/usr/bin/python3
"""End-to-end test of one thesis experiment in the simulator (issue 8): this test node runs the
main job's own experiment_stage code in-process (mapping, navigation or the unknown obstacle, from
its private parameters, exactly as thesis_experiments configures it), then checks the recording
against the simulator's ground truth with the report's own scoring.

Private parameters: those of experiment_stage, plus the bounds the test asserts:
``~min_precision``, ``~min_recall`` (mapping), ``~max_final_error`` [m] (navigation goals),
``~min_clearance`` [m] (obstacle), and ``~world_yaml`` (the ground-truth world)."""
import json
import os
import unittest

import rospy
import rostest

from diffbot_nav_py.evaluation import rmse, trajectory_errors
from diffbot_nav_py.experiments.report import MappingRun, Track
from diffbot_nav_py.mapio import load_map
from diffbot_base.ros import load_config
from diffbot_nav_py.experiments.stage import StageConfig
from diffbot_nav_py.ros.experiment_stage_node import make_stage

# the test's own bounds, beside the stage's parameters in its private namespace
BOUNDS = ("world_yaml", "min_precision", "min_recall", "max_rmse", "max_final_error", "min_clearance")


class ExperimentEndToEnd(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("e2e_experiment_test")
        config = load_config(StageConfig, "e2e_experiment_test", ignore=BOUNDS)
        stage = make_stage(config)
        stage.run()
        stage.finish()
        cls.stage = config.stage
        cls.result = json.load(open(rospy.get_param("~output")))
        cls.world = load_map(rospy.get_param("~world_yaml"))

    def track(self, key):
        return Track.from_rows(key, self.result.get(key) or [])

    def test_experiment(self):
        self.assertEqual(self.result.get("collisions"), 0, "the robot touched the world")
        getattr(self, "check_" + self.stage)()

    def check_mapping(self):
        self.assertEqual(self.result.get("map_saver_rc"), 0, "map_saver failed")
        saved = load_map(self.result["map_yaml"])
        truth = self.track("truth")
        run = MappingRun("e2e", self.world, saved, self.result["map_yaml"], truth, [], 0.0)
        score = run.score()
        slam = self.track("estimate")   # map -> base_link; the SLAM map starts at the world origin
        pos, _ = trajectory_errors(slam.times, slam.poses, truth.times, truth.poses)
        rospy.loginfo("e2e mapping: precision %.2f, recall %.2f, SLAM RMSE %.3f m over %.1f s",
                      score.precision, score.recall, rmse(pos), truth.times[-1] - truth.times[0])
        self.assertFalse(self.result["notes"], self.result["notes"])
        self.assertGreaterEqual(score.precision, rospy.get_param("~min_precision"))
        self.assertGreaterEqual(score.recall, rospy.get_param("~min_recall"))
        self.assertLessEqual(rmse(pos), rospy.get_param("~max_rmse"))

    def check_navigation(self):
        goals = self.result.get("goals", [])
        expected = len(rospy.get_param("~goals", [])) + bool(rospy.get_param("~obstacle_goal", {}))
        self.assertEqual(len(goals), expected, self.result.get("notes"))
        if rospy.get_param("~localize", "auto") == "auto":
            self.assertIsNotNone(self.result.get("convergence_time"),
                                 "not localised: %s" % self.result.get("localize_messages"))
            # amcl 2 s after taking the place: the place must be where the robot is then, not
            # where it was when the search began (the robot turns on while the search computes)
            rospy.loginfo("e2e navigation: localised, amcl then %s", self.result.get("localize_error"))
            self.assertLessEqual(self.result["localize_error_m"], rospy.get_param("~max_localize_error", 0.3))
            self.assertLessEqual(self.result["localize_error_deg"],
                                 rospy.get_param("~max_localize_error_deg", 12.0), self.result["localize_error"])
        for goal in goals:
            rospy.loginfo("e2e navigation: goal %s: %s after %.0f s, %.2f m from its true place (%s)",
                          goal["name"], goal["status"], goal["duration"], goal["final_error"], goal["note"])
            self.assertEqual(goal["status"], "reached", goal)
            self.assertLessEqual(goal["final_error"], rospy.get_param("~max_final_error"), goal)
            self.assertEqual(goal["collisions"], 0, goal)
        if rospy.get_param("~obstacle_goal", {}):
            person = goals[-1]
            self.assertIn("obstacle", person, "the person was never placed on the path")
            self.assertGreaterEqual(person["obstacle_clearance"], rospy.get_param("~min_clearance"), person)

if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "e2e_experiment_test", ExperimentEndToEnd)

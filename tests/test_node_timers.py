"""Every rospy.Timer in our nodes survives simulated time jumping back (issue 9, time jump):
without reset=True rospy's timer thread dies on ROSTimeMovedBackwardsException and the node goes
silent while looking alive (a kinect_sim that stopped rendering left amcl without scans)."""
import ast
import glob
import os

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def timer_calls():
    for path in glob.glob(os.path.join(ROOT, "src", "*", "src", "**", "*.py"), recursive=True):
        tree = ast.parse(open(path).read(), path)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "Timer" and getattr(node.func.value, "id", "") == "rospy"):
                yield os.path.relpath(path, ROOT), node


def test_there_are_timers_to_check():
    assert len(list(timer_calls())) >= 10


def test_every_rospy_timer_resets_on_a_time_jump():
    bad = [f"{path}:{call.lineno}" for path, call in timer_calls()
           if not any(k.arg == "reset" and getattr(k.value, "value", None) is True for k in call.keywords)]
    assert not bad, "rospy.Timer without reset=True: " + ", ".join(bad)

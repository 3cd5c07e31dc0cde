"""planning.trajectory_config: the ~TrajectoryPlannerROS/ parameters' checks and the strafe samples."""
import pytest

from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig


def test_strafe_samples_parse_the_comma_list():
    assert TrajectoryPlannerConfig().strafe_samples == [-0.3, -0.1, 0.1, 0.3]
    assert TrajectoryPlannerConfig(y_vels="0.2, ,-0.2").strafe_samples == [0.2, -0.2]
    with pytest.raises(ValueError, match="y_vels"):
        TrajectoryPlannerConfig(y_vels="0.1,fast").strafe_samples


@pytest.mark.parametrize("bad", [{"vx_samples": 0}, {"sim_time": 0.0}, {"max_vel_x": -0.5},
                                 {"min_vel_theta": 2.0}, {"goal_distance_metric": "euclid"},
                                 {"controller_frequency": 0.0}])
def test_inconsistent_parameters_are_refused(bad):
    with pytest.raises(ValueError):
        TrajectoryPlannerConfig(**bad)

"""The classical controllers driven through the world (thesis Section 3.3)."""

import numpy as np
import pytest

from lfdbook.nav import metrics
from lfdbook.nav.baselines import AStarElasticBands
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, ScenarioConfig, SocialNavEnv, random_scenario, rollout


def test_astar_elastic_bands_reaches_goals_among_static_pedestrians():
    env = SocialNavEnv()
    controller = AStarElasticBands(env)
    rng = np.random.default_rng(3)
    config = ScenarioConfig(p_static=1.0, min_peds=1, max_peds=6)
    episodes = [rollout(env, controller, random_scenario(rng, config)) for _ in range(40)]
    assert sum(ep.success for ep in episodes) >= 38
    assert not any(ep.collision for ep in episodes)


def test_astar_elastic_bands_goes_around_a_pedestrian_on_the_line():
    env = SocialNavEnv()
    scenario = Scenario(start=(-4.0, 0.0), goal=(4.0, 0.0), ped_pos=[(0.0, 0.0)],
                        ped_static=[True])
    ep = rollout(env, AStarElasticBands(env), scenario)
    assert ep.success and not ep.collision
    assert np.abs(ep.robot[:, 1]).max() > 0.4  # it left the straight line to pass
    assert np.linalg.norm(ep.robot - ep.peds[:, 0], axis=1).min() > 0.43


def test_sfm_and_astar_share_the_controller_protocol():
    env = SocialNavEnv()
    scenario = Scenario(start=(-3.0, -3.0), goal=(3.0, 3.0))
    for controller in (SFMController.for_env(env), AStarElasticBands(env)):
        ep = rollout(env, controller, scenario)
        assert ep.success


def test_astar_elastic_bands_needs_a_navigation_world():
    with pytest.raises(TypeError, match="env"):
        AStarElasticBands(object())


def test_metrics_of_episode_uses_the_worlds_radii_and_goal():
    env = SocialNavEnv()
    scenario = Scenario(start=(-4.0, 0.0), goal=(4.0, 0.0), ped_pos=[(0.0, 1.5)],
                        ped_static=[True])
    ep = rollout(env, SFMController.for_env(env), scenario)
    m = metrics.metrics_of_episode(ep)
    assert m.success == ep.success and m.collisions == 0
    assert m.time_to_goal == pytest.approx(metrics.time_to_goal(ep.robot, ep.goal, ep.dt,
                                                                ep.goal_radius))
    assert m.closest_distance == pytest.approx(
        np.linalg.norm(ep.robot - ep.peds[:, 0], axis=1).min())
    with pytest.raises(TypeError, match="episode"):
        metrics.metrics_of_episode(np.zeros((5, 2)))

"""The Social Force Model and the 2-D navigation world (thesis Section 3, Appendix A.2, B.1)."""

from __future__ import annotations

import dataclasses
import importlib
import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lfdbook.nav
from lfdbook.nav.sfm import (
    PEDESTRIAN_SFM,
    ROBOT_SFM,
    SFMController,
    SFMParams,
    sfm_step,
    social_forces,
)
from lfdbook.nav.world import (
    Episode,
    Scenario,
    ScenarioConfig,
    SocialNavEnv,
    observation_layout,
    random_scenario,
    rollout,
    split_observation,
)


def head_on(speed: float = 1.0, offset: float = 0.0) -> Scenario:
    """A pedestrian walking straight down the robot's start-goal line, towards the robot."""
    return Scenario(start=(0.0, -5.0), goal=(0.0, 5.0), ped_pos=[(offset, 3.0)],
                    ped_goals=[(offset, -7.0)], ped_speed=[speed])


# -- Gymnasium API ------------------------------------------------------------------------------

@pytest.mark.filterwarnings("ignore:.*Box observation space m.*infinity:UserWarning")
def test_env_checker_passes_on_registered_env():
    env = gym.make(lfdbook.nav.ENV_ID)
    check_env(env.unwrapped)
    env.close()


def test_registration_survives_reimport_and_passes_kwargs():
    importlib.reload(lfdbook.nav)
    env = gym.make("lfdbook/SocialNav-v0", num_peds_observed=3, peds_react_to_robot=False)
    assert env.observation_space.shape == (8 + 5 * 3,)
    assert env.unwrapped.peds_react_to_robot is False
    env.close()


def test_same_seed_same_scenario_and_trajectory():
    def run(seed):
        env = SocialNavEnv()
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(123)
        traj = [obs]
        for _ in range(60):
            obs, *_ = env.step(rng.uniform(-1, 1, 2))
            traj.append(obs)
        return env.scenario, np.stack(traj)

    sc1, tr1 = run(7)
    sc2, tr2 = run(7)
    sc3, _ = run(8)
    assert sc1 == sc2
    np.testing.assert_array_equal(tr1, tr2)
    assert sc1 != sc3


def test_speed_and_acceleration_limits_hold_for_any_action():
    env = SocialNavEnv(max_speed=0.8, max_accel=1.2, max_steps=400)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    vel = [np.zeros(2)]
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(rng.uniform(-5, 5, 2))
        vel.append(info["robot_vel"])
        if terminated or truncated:
            break
    vel = np.array(vel)
    assert len(vel) > 20
    assert np.linalg.norm(vel, axis=1).max() <= 0.8 + 1e-9
    acc = np.linalg.norm(np.diff(vel, axis=0), axis=1) / env.dt
    assert acc.max() <= 1.2 + 1e-9
    assert acc.max() > 1.1  # the limit was actually reached, so it was tested


def test_observation_layout_nearest_first_and_masked():
    layout = observation_layout(4)
    assert layout["robot_pos"] == slice(0, 2) and layout["goal_rel"] == slice(6, 8)
    assert layout["peds"] == slice(8, 28)
    sc = Scenario(start=(0, 0), goal=(5, 0), ped_pos=[(3, 0), (0, 1.5), (-6, 0)],
                  bounds=((-8, -8), (8, 8)))
    env = SocialNavEnv(num_peds_observed=4, sensor_range=5.0)
    obs, info = env.reset(options={"scenario": sc})
    assert env.observation_space.contains(obs)
    parts = split_observation(obs, 4)
    np.testing.assert_allclose(parts["goal_rel"], (5, 0))
    np.testing.assert_allclose(parts["peds"][:, :2], [(0, 1.5), (3, 0), (0, 0), (0, 0)])
    np.testing.assert_array_equal(parts["peds"][:, 4], [1, 1, 0, 0])  # (-6, 0) is out of range
    assert info["ped_pos"].shape == (3, 2) and math.isclose(info["min_ped_distance"], 1.5)


# -- the Social Force Model ---------------------------------------------------------------------

@pytest.mark.parametrize("params", [PEDESTRIAN_SFM, ROBOT_SFM, SFMParams(anisotropy=1.0)])
def test_pair_forces_are_symmetric_and_repulsive(params):
    pos = np.array([[0.0, 0.0], [0.8, 0.0]])
    # Goals on the agents themselves: no driving force, so only the pair repulsion is left.
    acc = social_forces(pos, np.zeros((2, 2)), pos, params)
    np.testing.assert_allclose(acc[0], -acc[1], atol=1e-12)
    assert acc[0, 0] < 0 < acc[1, 0] and abs(acc[0, 1]) < 1e-12
    w = params.anisotropy + (1 - params.anisotropy) * 0.5  # cos(phi) = 0 without a direction
    expected = params.strength * math.exp((2 * params.radius - 0.8) / params.range) * w
    assert math.isclose(acc[1, 0], expected, rel_tol=1e-9)


def test_coinciding_agents_give_no_nan_and_separate():
    pos = np.array([[1.0, 2.0], [1.0, 2.0]])
    acc = social_forces(pos, np.zeros((2, 2)), pos + 3.0, PEDESTRIAN_SFM,
                        others_pos=[(1.0, 2.0)], obstacles=[(1.0, 2.0, 0.5)],
                        walls=[(0.0, 2.0, 2.0, 2.0)])
    assert np.all(np.isfinite(acc))
    new_pos, new_vel = sfm_step(pos, np.zeros((2, 2)), pos, PEDESTRIAN_SFM, dt=0.1)
    assert np.all(np.isfinite(new_pos)) and np.linalg.norm(new_pos[0] - new_pos[1]) > 0.01
    assert np.linalg.norm(new_vel, axis=1).max() <= PEDESTRIAN_SFM.max_speed + 1e-12


def test_obstacle_and_wall_push_away_and_speed_is_capped():
    pos = np.array([[0.0, 0.3]])
    acc = social_forces(pos, np.zeros((1, 2)), pos, walls=[(-1.0, 0.0, 1.0, 0.0)])
    assert acc[0, 1] > 0 and abs(acc[0, 0]) < 1e-12
    acc = social_forces(pos, np.zeros((1, 2)), pos, obstacles=[(0.5, 0.3, 0.2)])
    assert acc[0, 0] < 0
    fast = np.array([[10.0, 0.0]])
    _, vel = sfm_step(pos, fast, pos + (5.0, 0.0), dt=0.1)
    assert math.isclose(np.linalg.norm(vel), PEDESTRIAN_SFM.max_speed)


def test_sfm_controller_reaches_goal_in_empty_world():
    env = SocialNavEnv()
    sc = Scenario(start=(-4.0, -3.0), goal=(4.0, 3.0))
    ep = rollout(env, SFMController.for_env(env), sc)
    assert ep.success and not ep.collision and not ep.truncated
    assert np.linalg.norm(ep.robot[-1] - sc.goal) < env.goal_radius
    assert ep.num_steps * ep.dt < 30.0  # 10 m at the 0.6 m/s desired speed, plus the start-up


@pytest.mark.parametrize("react", [False, True])
@pytest.mark.parametrize("offset", [0.0, 0.2])
def test_sfm_controller_evades_head_on_pedestrian(react, offset):
    env = SocialNavEnv(peds_react_to_robot=react)
    ep = rollout(env, SFMController.for_env(env), head_on(1.2, offset))
    closest = np.linalg.norm(ep.robot[:, None, :] - ep.peds, axis=-1).min()
    assert ep.success and not ep.collision
    assert closest > env.robot_radius + env.ped_radius
    # The pedestrian really came through: it ends up behind the robot's start line.
    assert ep.peds[-1, 0, 1] < -2.0


def test_controller_command_respects_robot_limits():
    ctrl = SFMController(max_speed=0.5, max_accel=1.0, dt=0.1)
    v = np.array([0.45, 0.0])
    cmd = ctrl.command((0, 0), v, (10, 0), ped_pos=[(0.5, 0.0)], ped_vel=[(-1.0, 0.0)])
    assert np.linalg.norm(cmd) <= 0.5 + 1e-12
    assert np.linalg.norm(cmd - v) <= 1.0 * 0.1 + 1e-12


def test_controller_protocol_matches_explicit_command():
    env = SocialNavEnv(scenario_config=ScenarioConfig(min_peds=4))
    obs, info = env.reset(seed=2)
    for _ in range(20):
        obs, _, _, _, info = env.step(np.array([0.5, 0.2]))
    ctrl = SFMController.for_env(env)
    explicit = ctrl.command(info["robot_pos"], info["robot_vel"], info["goal"], info["ped_pos"],
                            info["ped_vel"], obstacles=info["obstacles"], walls=info["walls"])
    np.testing.assert_allclose(ctrl(obs, info), explicit, atol=1e-6)


# -- the world ----------------------------------------------------------------------------------

def test_pedestrian_reaction_to_robot_is_an_explicit_option():
    # The robot stands on the pedestrian's line.  Ignoring it, the pedestrian walks into it;
    # reacting (the classic SFM, no side bias), it stops in front of it.
    outcome = {}
    for react in (False, True):
        env = SocialNavEnv(peds_react_to_robot=react, max_steps=150)
        env.reset(options={"scenario": head_on(1.0)})
        closest, terminated, truncated = math.inf, False, False
        while not (terminated or truncated):
            _, _, terminated, truncated, info = env.step(np.zeros(2))
            closest = min(closest, info["min_ped_distance"])
        outcome[react] = (info["collision"], closest)
    assert outcome[False][0] is True
    assert outcome[True][0] is False and outcome[True][1] > 0.43 + 0.2


def test_collision_terminates_and_is_flagged():
    sc = Scenario(start=(0, 0), goal=(5, 0), ped_pos=[(1.5, 0.0)])
    env = SocialNavEnv()
    env.reset(options={"scenario": sc})
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        if terminated:
            break
    assert terminated and not truncated and info["collision"] and not info["success"]
    assert info["collision_with"] == "pedestrian" and reward < -5
    assert info["min_ped_distance"] < env.robot_radius + env.ped_radius
    wall = Scenario(start=(0, 0), goal=(5, 0), walls=[(1.0, -1.0, 1.0, 1.0)])
    env.reset(options={"scenario": wall})
    for _ in range(100):
        *_, terminated, _, info = env.step(np.array([1.0, 0.0]))
        if terminated:
            break
    assert info["collision_with"] == "wall"


def test_time_limit_truncates():
    env = SocialNavEnv(max_steps=5)
    env.reset(options={"scenario": Scenario(start=(0, 0), goal=(5, 0))})
    for _ in range(5):
        _, _, terminated, truncated, _ = env.step(np.zeros(2))
    assert truncated and not terminated


def test_static_pedestrians_stay_put():
    sc = Scenario(start=(0, 0), goal=(6, 0), ped_pos=[(3.0, 0.6), (1.0, 3.0)],
                  ped_goals=[(3.0, 0.6), (1.0, -3.0)])
    assert sc.ped_static.tolist() == [True, False]
    env = SocialNavEnv()
    ep = rollout(env, SFMController.for_env(env), sc, max_steps=80)
    np.testing.assert_array_equal(ep.peds[:, 0], np.broadcast_to((3.0, 0.6), (len(ep.peds), 2)))
    assert np.linalg.norm(ep.peds[-1, 1] - ep.peds[0, 1]) > 1.0


def test_rollout_records_what_metrics_need():
    env = gym.make("lfdbook/SocialNav-v0")
    ep = rollout(env, lambda obs, info: env.action_space.sample(), max_steps=40, seed=11)
    env.close()
    assert isinstance(ep, Episode)
    p = ep.scenario.num_peds
    steps = ep.num_steps
    assert ep.robot.shape == (steps + 1, 2) and ep.peds.shape == (steps + 1, p, 2)
    assert ep.actions.shape == (steps, 2) and ep.dt == 0.1
    assert ep.truncated or ep.success or ep.collision
    np.testing.assert_array_equal(ep.robot[0], ep.scenario.start)


def test_random_scenarios_follow_the_config():
    cfg = ScenarioConfig(min_peds=2, max_peds=6, p_static=0.5)
    rng = np.random.default_rng(0)
    for _ in range(20):
        sc = random_scenario(rng, cfg)
        assert 0 <= sc.num_peds <= 6
        assert np.linalg.norm(sc.goal - sc.start) >= cfg.min_start_goal_distance
        assert np.all(np.abs(sc.ped_pos) <= 5.0 + 1e-9)
        if sc.num_peds:
            assert np.linalg.norm(sc.ped_pos - sc.start, axis=1).min() >= cfg.clearance


def test_scenario_round_trip_through_json():
    env = SocialNavEnv(scenario_config=ScenarioConfig(min_peds=3))
    obs, _ = env.reset(seed=5)
    sc = dataclasses.replace(env.scenario, obstacles=[(1.0, 1.0, 0.4)],
                             walls=[(-6.0, 6.0, 6.0, 6.0)])
    back = Scenario.from_dict(json.loads(json.dumps(sc.to_dict())))
    assert back == sc
    obs2, _ = env.reset(options={"scenario": sc.to_dict()})
    obs3, _ = env.reset(options={"scenario": back})
    np.testing.assert_array_equal(obs2, obs3)
    empty = Scenario(start=(0, 0), goal=(1, 1))
    assert Scenario.from_dict(json.loads(json.dumps(empty.to_dict()))) == empty


# -- bad inputs name the argument ---------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "name"), [
    ({"start": (0, 0, 0)}, "start"),
    ({"goal": (np.nan, 0)}, "goal"),
    ({"ped_pos": [(1, 1, 1)]}, "ped_pos"),
    ({"ped_pos": [(1, np.nan)]}, "ped_pos"),
    ({"ped_pos": [(1, 1)], "ped_goals": [(1, 1), (2, 2)]}, "ped_goals"),
    ({"ped_pos": [(1, 1)], "ped_static": [True, False]}, "ped_static"),
    ({"ped_pos": [(1, 1)], "ped_goals": [(2, 2)], "ped_speed": [-1.0]}, "ped_speed"),
    ({"obstacles": [(0, 0, -1)]}, "obstacles"),
    ({"walls": [(0, 0, 1)]}, "walls"),
    ({"bounds": ((1, 1), (0, 0))}, "bounds"),
])
def test_bad_scenarios_raise_naming_the_argument(kwargs, name):
    base = {"start": (0, 0), "goal": (3, 3)}
    with pytest.raises(ValueError, match=name):
        Scenario(**{**base, **kwargs})


def test_bad_env_and_sfm_inputs_raise_naming_the_argument():
    with pytest.raises(ValueError, match="dt"):
        SocialNavEnv(dt=-0.1)
    with pytest.raises(ValueError, match="max_accel"):
        SocialNavEnv(max_accel=0.0)
    with pytest.raises(TypeError, match="peds_react_to_robot"):
        SocialNavEnv(peds_react_to_robot="yes")
    env = SocialNavEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"scenaro": None})
    with pytest.raises(ValueError, match="pos"):
        social_forces([[np.nan, 0.0]], [[0.0, 0.0]], [[1.0, 1.0]])
    with pytest.raises(ValueError, match="vel"):
        social_forces([[0.0, 0.0]], [[0.0, 0.0], [1.0, 1.0]], [[1.0, 1.0]])
    with pytest.raises(ValueError, match="dt"):
        sfm_step([[0.0, 0.0]], [[0.0, 0.0]], [[1.0, 1.0]], dt=-0.1)
    with pytest.raises(ValueError, match="relaxation_time"):
        SFMParams(relaxation_time=0.0)
    with pytest.raises(ValueError, match="anisotropy"):
        SFMParams(anisotropy=1.5)

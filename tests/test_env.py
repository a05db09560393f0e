"""The Gymnasium environment ``bldcsim.env.BldcEnv``."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bldcsim.env  # noqa: F401  registers the ids
from bldcsim.config import ConfigError
from bldcsim.env import BldcEnv

SENSORED_SHORT = {"control.sensorless": False, "simulation.duration": 0.005}


@pytest.mark.parametrize(("action", "overrides"), [
    ("torque_reference", {"simulation.duration": 0.02}),
    ("switch_states", SENSORED_SHORT),
    ("switch_states", {**SENSORED_SHORT, "sensors.position": "hall"}),
    ("duty", {**SENSORED_SHORT, "sensors.position": "hall", "control.pwm.frequency": 20e3,
              "control.control_period": 50e-6}),
])
def test_the_environment_passes_gymnasiums_checker(action, overrides):
    env = BldcEnv("paper", action, overrides)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (len(env.observation_names),)


def test_the_observation_is_what_the_controller_reads_at_the_instant():
    # A sensored drive with an encoder: the angle observed is the rotor's, the currents the
    # measured ones (here without noise, the plant's), the reference the scenario's.
    env = BldcEnv("paper", "switch_states", SENSORED_SHORT, initial_angle_deg=(30.0, 30.0))
    obs, info = env.reset(seed=3)
    names = env.observation_names
    assert obs[names.index("theta_m_rad")] == pytest.approx(np.radians(30.0))
    assert obs[names.index("v_dc")] == 300.0
    assert obs[names.index("speed_ref_rad_s")] == pytest.approx(1500.0 * np.pi / 30.0)
    for _ in range(20):
        obs, _, _, _, info = env.step(2)
    currents = obs[[names.index(n) for n in ("i_a", "i_b", "i_c")]]
    np.testing.assert_allclose(currents, info["currents_a"], atol=1e-12)
    assert np.abs(currents).max() > 0.5
    assert obs[names.index("theta_m_rad")] == pytest.approx(info["theta_m_rad"] % (2 * np.pi))


def test_the_same_seed_gives_the_same_episode_and_another_seed_another_angle():
    overrides = {**SENSORED_SHORT, "sensors.current_noise": 0.05}

    def episode(seed):
        env = BldcEnv("paper", "switch_states", overrides, initial_angle_deg=(0.0, 360.0))
        observations = [env.reset(seed=seed)[0]]
        actions = np.random.default_rng(7).integers(0, 7, 100)
        for action in actions:
            observations.append(env.step(int(action))[0])
        return np.array(observations)

    first, again, other = episode(11), episode(11), episode(12)
    np.testing.assert_array_equal(first, again)
    angle = BldcEnv("paper", "switch_states", overrides).observation_names.index("theta_m_rad")
    assert first[0, angle] != other[0, angle]
    assert not np.array_equal(first[:, 0], other[:, 0])  # the noise differs too


def test_a_fixed_voltage_vector_ends_the_episode_by_the_over_current_trip():
    env = BldcEnv("paper", "switch_states", {"control.sensorless": False})
    env.reset(seed=0)
    steps = 0
    while True:
        _, reward, terminated, truncated, info = env.step(1)
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["protection"].startswith("over-current")
    assert steps * 20e-6 < 0.01  # 300 V on 26 mH: 20 A within a few milliseconds
    assert steps * 20e-6 == pytest.approx(1.8e-3, abs=0.06e-3)  # 2·L_s·20 A / 300 V = 1.7 ms
    assert reward < 0.0


def test_a_positive_duty_runs_the_rotor_forward_and_a_negative_one_backward():
    # On Hall sensors the six-step stage conducts the pair that motors in the duty's sense;
    # 4 % of 300 V (12 V on the pair) stays under the 20 A trip at stall. From rest at 0° the
    # two senses mirror each other exactly. (Unloaded, the current turns discontinuous and
    # the floating off-time lifts the mean voltage: the rotor settles above 12 V / (2·Ke).)
    speeds = {}
    for duty in (0.04, -0.04):
        env = gymnasium.make("bldcsim/PaperSixStep-v0",
                             overrides={"simulation.duration": 0.05, "load.kind": "none"})
        env.reset(seed=0)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(np.array([duty]))
            done = terminated or truncated
        assert truncated and info["protection"] == "none"
        speeds[duty] = info["speed_rad_s"]
    assert speeds[0.04] > 12.0 / (2.0 * 0.4)
    assert speeds[-0.04] == pytest.approx(-speeds[0.04], rel=1e-9)


def test_an_episode_runs_to_the_scenarios_duration_and_is_truncated_there():
    env = BldcEnv("paper", "torque_reference", {"simulation.duration": 0.05})
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(np.array([0.0]))
        steps += 1
        done = terminated or truncated
    assert truncated and not terminated
    assert steps == 50  # one per 1 ms speed period
    assert info["time_s"] == pytest.approx(0.05)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))


def test_a_proportional_agent_runs_the_sensorless_drive_up_to_its_reference(tmp_path):
    # The agent is the speed law below which the paper's start-up, observer and DTC work; a
    # proportional law on the drive's own estimate reaches the reference (to within its
    # steady error) and the episode is a run like any other.
    env = gymnasium.make("bldcsim/Paper-v0", overrides={"simulation.duration": 0.8,
                                                        "load.time": 2.0})
    obs, info = env.reset(seed=0)
    names = env.unwrapped.observation_names
    ref, est = names.index("speed_ref_rad_s"), names.index("speed_est_rad_s")
    done = False
    while not done:
        torque = 0.4 * (obs[ref] - obs[est])
        obs, reward, terminated, truncated, info = env.step(np.array([torque]))
        done = terminated or truncated
    assert truncated and info["protection"] == "none"
    assert abs(info["speed_rad_s"] - info["speed_ref_rad_s"]) < 0.02 * info["speed_ref_rad_s"]
    assert reward > -1e-3
    folder = env.unwrapped.save(tmp_path / "episode")
    assert (folder / "metrics.json").is_file() and (folder / "report.html").is_file()
    assert env.unwrapped.result().metrics["final_speed_rpm"] > 1400.0


@pytest.mark.parametrize("vector_env", [gymnasium.vector.SyncVectorEnv,
                                        gymnasium.vector.AsyncVectorEnv])
def test_vectorised_environments_step_in_parallel(vector_env):
    envs = vector_env([lambda: BldcEnv("paper", "switch_states", SENSORED_SHORT)] * 2)
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 9)
    for _ in range(5):
        obs, rewards, terminated, truncated, _ = envs.step(np.array([1, 4]))
    assert obs.shape == (2, 9) and rewards.shape == (2,)
    assert not np.array_equal(obs[0], obs[1])
    envs.close()


def test_bad_arguments_are_refused_with_the_setting_named():
    with pytest.raises(ConfigError, match="action"):
        BldcEnv("paper", "duty_cycle")
    with pytest.raises(ConfigError, match="initial_angle_deg"):
        BldcEnv("paper", "switch_states", SENSORED_SHORT, initial_angle_deg=(90.0, 10.0))
    env = BldcEnv("paper", "switch_states", SENSORED_SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="voltage vector"):
        env.step(7)
    env = BldcEnv("paper", "torque_reference", {"simulation.duration": 0.01})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="torque reference"):
        env.step(np.array([np.nan]))

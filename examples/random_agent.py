"""A random agent in the Gymnasium environment
===========================================

A random agent as the commutation stage of the paper's motor, in the Gymnasium environment.

Each control period (20 µs) the agent picks one of the seven voltage vectors at random; the
environment observes what the drive measures and rewards speed tracking against current. A
random agent's vectors average to no torque: the rotor stays within a few rpm of standstill
until the scenario's 3 N·m load step at 1 s, an active torque, which then drives it backwards
(about −1500 rpm at 1.5 s). The episode ends at the scenario's duration, or earlier if the
over-current trip opens the legs. Prints each episode's length, return and end.

Run: ``python examples/random_agent.py [EPISODES]``
"""

import sys
import time

import gymnasium

import bldcsim.env  # noqa: F401  registers the ids


def main(episodes: int) -> None:
    env = gymnasium.make("bldcsim/PaperSwitchStates-v0")
    for episode in range(episodes):
        obs, info = env.reset(seed=episode)
        total, steps, started = 0.0, 0, time.perf_counter()
        while True:
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            total += reward
            steps += 1
            if terminated or truncated:
                break
        wall = time.perf_counter() - started
        end = info["protection"] if terminated else "the scenario's duration"
        print(f"episode {episode}: {steps} steps ({info['time_s'] * 1e3:.1f} ms simulated), "
              f"return {total:.2f}, ended by {end}, {steps / wall:,.0f} steps/s, "
              f"speed {info['speed_rad_s'] * 30 / 3.141592653589793:.0f} rpm")
    env.close()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)

"""Stable-Baselines3 on the envs as they are: SB3's env checker, then a short PPO run.

The envs are contextual bandits (one step = one whole simulated episode): with goal
randomisation, the observation (start, goal, duration of each task) is the context and the action
the full DMP parameter vector. Needs the optional extra: ``pip install -e ".[rl]"`` (PyTorch).

    python examples/sb3_ppo.py [--timesteps 256] [--goal-noise 0.03] [--envs 2]
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym

import mtof_gym  # noqa: F401  (registers the envs)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--env", default="MTOF-Configuration-v2")
    p.add_argument("--timesteps", type=int, default=256, help="episodes in total (1 s CPU each)")
    p.add_argument("--goal-noise", type=float, default=0.03, help="goal randomisation [m]")
    p.add_argument("--envs", type=int, default=2, help="parallel envs (SubprocVecEnv)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_checker import check_env
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv
    except ImportError:
        print('stable-baselines3 is not installed: pip install -e ".[rl]"')
        return 2

    # SB3's checker passes; it only recommends float32 actions (the envs use float64 so that the
    # black-box optimisers' parameters reach the DMPs exactly).
    check_env(gym.make(args.env, goal_noise=args.goal_noise).unwrapped)
    print("SB3 env checker: ok")
    venv = make_vec_env(
        args.env,
        n_envs=args.envs,
        seed=args.seed,
        env_kwargs={"goal_noise": args.goal_noise},
        vec_env_cls=SubprocVecEnv if args.envs > 1 else None,
    )
    # One step per episode: tiny rollout buffers, a small network, no discounting needed. The
    # action box is the whole DMP range; SB3's default std of 1 mostly samples falls, so start
    # narrow (std 0.08, the scale the black-box optimisers use).
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=32,
        batch_size=32,
        n_epochs=4,
        gamma=0.0,
        learning_rate=3e-4,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": -2.5},
        seed=args.seed,
        verbose=1,
    )
    model.learn(total_timesteps=args.timesteps)
    obs = venv.reset()
    _, rewards, _, infos = venv.step(model.predict(obs, deterministic=True)[0])
    for reward, info in zip(rewards, infos, strict=True):
        print(f"deterministic policy: reward {reward:.4f}, final errors {info['final_errors']}")
    venv.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

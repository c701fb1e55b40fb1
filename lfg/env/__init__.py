"""Gym-family wrappers of the game for multi-agent RL users."""

from lfg.env.pettingzoo import PursuitEvasionEnv

__all__ = ["PursuitEvasionEnv"]

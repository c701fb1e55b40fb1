"""What a robot is asked to do in a game (paper Sec. V), as a pytree the policies read."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

TASK_KINDS = ("free", "edge", "adversarial", "cooperative")


class TaskSpec(eqx.Module):
    """The robot's task in each game of a batch.

    Attributes (*B batch axes):
        kind: "free", "edge", "adversarial" or "cooperative" (static).
        optimal_goal: (*B) int32 goal g* known only to the robot (cooperative), else -1.
        target_human: (*B) int32 human the robot should lead (edge task), else -1.
    """

    kind: str = eqx.field(static=True)
    optimal_goal: jax.Array
    target_human: jax.Array


def free_task(batch_shape: tuple[int, ...] = ()) -> TaskSpec:
    """No task: for policies that ignore it."""
    none = jnp.full(batch_shape, -1, jnp.int32)
    return TaskSpec("free", none, none)

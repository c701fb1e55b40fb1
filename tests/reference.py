"""Plain NumPy reference implementations (loops, no JAX) that anchor the jitted core."""

from __future__ import annotations

import numpy as np

DX = {0: 0, 1: 0, 2: 0, 3: -1, 4: 1}
DY = {0: 0, 1: 1, 2: -1, 3: 0, 4: 0}


def bodies_reference(old, new, speeds, body_radius):
    """The body rule of lfg.game.bodies, one agent pair at a time."""
    old = np.asarray(old, np.float64)
    new = np.array(new, np.float64)
    if body_radius <= 0:
        return new
    contact = 2 * body_radius
    n = len(old)

    def intrudes(p_new, p_old, q):
        after, before = np.hypot(*(p_new - q)), np.hypot(*(p_old - q))
        return after < contact and after < before - 1e-4

    moved = new.copy()
    for i in range(n):
        if any(intrudes(new[i], old[i], old[j]) for j in range(n) if j != i):
            moved[i] = old[i]
    out = moved.copy()
    for i in range(n):
        for j in range(i + 1, n):
            after = np.hypot(*(moved[i] - moved[j]))
            before = np.hypot(*(old[i] - old[j]))
            if after < contact and after < before - 1e-4:
                ci = before - np.hypot(*(moved[i] - old[j]))
                cj = before - np.hypot(*(moved[j] - old[i]))
                if ci > cj + 1e-4 or (abs(ci - cj) <= 1e-4 and speeds[i] > speeds[j]):
                    out[i] = old[i]
                else:
                    out[j] = old[j]
    return out


def step_reference(
    pos,
    goal,
    alive,
    t,
    done,
    actions,
    speeds,
    canvas,
    radius,
    needed,
    end_on,
    max_steps,
    body_radius=0.0,
):
    """One game step; returns (pos, alive, t, done)."""
    pos = np.array(pos, np.float64)
    alive = np.array(alive, bool)
    if done:
        return pos, alive, t, done
    old = pos.copy()
    for i, a in enumerate(actions):
        pos[i, 0] = min(max(pos[i, 0] + DX[int(a)] * speeds[i], 0.0), canvas)
        pos[i, 1] = min(max(pos[i, 1] + DY[int(a)] * speeds[i], 0.0), canvas)
    pos = bodies_reference(old, pos, speeds, body_radius)
    captured_any = False
    for g in range(len(goal)):
        if not alive[g]:
            continue
        n = sum(np.hypot(*(pos[i] - goal[g])) <= radius for i in range(len(pos)))
        if n >= needed:
            alive[g] = False
            captured_any = True
    t = t + 1
    done = (not alive.any()) or t >= max_steps or (end_on == "first" and captured_any)
    return pos, alive, t, done


def force_reference(
    q, attract, attract_w, repel, repel_w, eps, eta, gamma0, quad_radius, repulsion="squared"
):
    """-grad U for one agent: q (2,), attract (K, 2), repel (J, 2)."""
    f = np.zeros(2)
    for p, w in zip(attract, attract_w, strict=True):
        d = np.asarray(p, float) - q
        rho = np.hypot(*d)
        gain = eps * w
        if quad_radius is not None and rho > quad_radius:
            gain *= quad_radius / rho
        f += gain * d
    for p, w in zip(repel, repel_w, strict=True):
        r = q - np.asarray(p, float)
        g = np.hypot(*r)
        if g >= gamma0 or g == 0 or w == 0:
            continue
        if repulsion == "squared":
            mag = eta * (1 / g - 1 / gamma0) / g**2
        else:
            mag = 0.5 * eta / g**2
        f += w * mag * r / g
    return f


def best_action_reference(f, flat_tol=1e-3):
    """First maximiser of displacement . f over (stay, up, down, left, right)."""
    if np.hypot(*f) <= flat_tol:
        return 0
    scores = [0.0, f[1], -f[1], -f[0], f[0]]
    return int(np.argmax(scores))

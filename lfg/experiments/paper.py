"""The paper's published numbers, to print beside ours (shared/paper.txt)."""

from __future__ import annotations

# Sec. III-A: validation accuracy of the pairwise model.
VAL_ACCURACY = {
    "2 players, simulated": 0.83,
    "3 players, simulated": 0.74,
    "2 players, human": 0.65,
    "2 players, mixed": 0.65,
}

# Table I: (training data, testing data) -> (LFG accuracy, random accuracy).
TABLE_I = {
    ("2 players, simulated", "3 players, simulated"): (0.67, 0.29),
    ("2 players, simulated", "4 players, simulated"): (0.45, 0.23),
    ("2 players, simulated", "5 players, simulated"): (0.41, 0.19),
    ("2 players, simulated", "2 players, human"): (0.68, 0.44),
    ("2 players, simulated", "3 players, human"): (0.47, 0.29),
    ("2 players, mixed", "3 players, simulated"): (0.44, 0.29),
    ("2 players, mixed", "4 players, simulated"): (0.38, 0.23),
    ("2 players, mixed", "5 players, simulated"): (0.28, 0.19),
    ("2 players, mixed", "2 players, human"): (0.69, 0.44),
    ("2 players, mixed", "3 players, human"): (0.44, 0.29),
    ("3 players, simulated", "4 players, simulated"): (0.53, 0.23),
    ("3 players, simulated", "5 players, simulated"): (0.50, 0.19),
    ("3 players, simulated", "3 players, human"): (0.63, 0.29),
}

# Fig. 7: mean smoothed w_{i,r} over 10 tasks.
FIG7 = {"LFG": 0.73, "random": 0.26}

ADVERSARIAL_POLICIES = (
    "LFG_closest_pursuer",
    "LFG_influential_pursuer",
    "random",
    "to_one_pursuer",
    "to_farthest_goal",
)
# The paper's own LFG rows of Tables II-IV (the rest are its baselines).
LFG_ROWS = ("LFG_closest_pursuer", "LFG_influential_pursuer")
COOPERATIVE_POLICIES = (
    "LFG_closest_pursuer",
    "LFG_influential_pursuer",
    "random",
    "to_target_goal",
    "to_goal_farthest_player",
)

# Table II (m = 2): policy -> {n: (mean, std)} game time over 50 games.
TABLE_II = {
    "LFG_closest_pursuer": {
        3: (233.04, 51.82),
        4: (305.08, 49.48),
        5: (461.18, 55.73),
        6: (550.88, 51.67),
    },
    "LFG_influential_pursuer": {
        3: (201.94, 45.15),
        4: (286.44, 48.54),
        5: (414.78, 50.98),
        6: (515.92, 48.80),
    },
    "random": {3: (129.2, 32.66), 4: (209.40, 39.86), 5: (388.92, 53.24), 6: (437.16, 43.17)},
    "to_one_pursuer": {
        3: (215.04, 50.00),
        4: (231.42, 44.69),
        5: (455.16, 58.35),
        6: (472.36, 49.75),
    },
    "to_farthest_goal": {
        3: (132.84, 34.22),
        4: (198.5, 36.14),
        5: (382.08, 52.59),
        6: (445.64, 46.77),
    },
}

# Table III (n = 4): policy -> {m: (mean, std)}.
TABLE_III = {
    "LFG_closest_pursuer": {
        1: (210.94, 33.23),
        2: (305.08, 49.48),
        3: (289.22, 52.99),
        4: (343.00, 55.90),
    },
    "LFG_influential_pursuer": {
        1: (239.04, 39.73),
        2: (286.44, 48.54),
        3: (219.56, 41.00),
        4: (301.80, 52.00),
    },
    "random": {1: (155.94, 21.42), 2: (209.40, 39.86), 3: (205.74, 43.05), 4: (294.62, 54.01)},
    "to_one_pursuer": {
        1: (123.58, 9.56),
        2: (231.42, 44.69),
        3: (225.52, 41.47),
        4: (317.92, 54.75),
    },
    "to_farthest_goal": {
        1: (213.36, 34.83),
        2: (198.5, 36.14),
        3: (218.68, 43.67),
        4: (258.30, 50.64),
    },
}

# Table IV (n = 4): policy -> {m: success rate over 100 games}.
TABLE_IV = {
    "LFG_closest_pursuer": {2: 0.59, 3: 0.38, 4: 0.29, 5: 0.27, 6: 0.22},
    "LFG_influential_pursuer": {2: 0.57, 3: 0.36, 4: 0.32, 5: 0.24, 6: 0.19},
    "random": {2: 0.55, 3: 0.35, 4: 0.24, 5: 0.21, 6: 0.20},
    "to_target_goal": {2: 0.60, 3: 0.42, 4: 0.28, 5: 0.24, 6: 0.21},
    "to_goal_farthest_player": {2: 0.47, 3: 0.29, 4: 0.17, 5: 0.19, 6: 0.21},
}

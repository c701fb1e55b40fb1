"""lfg: leader-follower graphs for understanding and influencing human(-robot) teams.

Implements "Influencing Leading and Following in Human-Robot Teams" (Kwon, Li, Bucquet,
Sadigh): a pursuit-evasion game, simulated humans, a scalable pairwise leadership-score
model, the leader-follower graph, and robot influence planning.
"""

__version__ = "0.1.0"

from lfg.errors import LfgError  # noqa: E402

__all__ = ["LfgError", "__version__"]

"""Pictures of games: single frames, GIF/PNG files of recorded games, contact sheets.

Pure NumPy + Pillow. Style follows the paper's figures: green circles are goals, orange
triangles humans, black squares with a pointed front robots, dashed trails, arrows
follower -> leader (dashed green to a goal), magenta rings on initiators, and a legend.
Games are drawn zoomed to their agents by default (`view="canvas"` for the whole plane).
"""

from lfg.render.draw import Edge, draw_frame, render_state
from lfg.render.game import frame_steps, game_view, render_game, render_grid
from lfg.render.graph_overlay import graph_edges

__all__ = [
    "Edge",
    "draw_frame",
    "frame_steps",
    "game_view",
    "graph_edges",
    "render_game",
    "render_grid",
    "render_state",
]

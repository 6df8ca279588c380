"""Episodes from Python: the built-in planners by name, or a planner of one's own."""

import json

from . import _isolate
from .scenes import scene_text


def run(scenes, planner="lookahead", lost_policy="remove", adapter="auto"):
    """Runs ``planner`` (a name: ``"paper"``, ``"naive"``, ``"lookahead"``; a Python callable
    ``f(perception) -> push or None``; a class, made fresh for each episode; or a list of
    these) on ``scenes`` (JSON texts, paths or ``"paper-NN"``; ``"paper"`` for all ten) in
    parallel, and returns what ``isolate run --json`` prints, as a dict.

    A push is ``(start, end)`` or ``(start, end, target)`` in world metres (``target``: the
    point the push is sent for, which names the brick a lost push is charged to; the start
    by default) or a dict with ``start``, ``end`` and optionally ``target``,
    ``speed_m_per_s``, ``reason``. ``None`` means the planner sees nothing to push: the
    episode ends.
    """
    if isinstance(scenes, str) and scenes == "paper":
        scenes = [f"paper-{k:02}" for k in range(1, 11)]
    elif isinstance(scenes, str):
        scenes = [scenes]
    texts = [scene_text(s) for s in scenes]
    planners = planner if isinstance(planner, (list, tuple)) else [planner]
    return json.loads(_isolate.run(texts, list(planners), lost_policy=lost_policy, adapter=adapter))

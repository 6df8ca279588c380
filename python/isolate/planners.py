"""Episodes from Python: the built-in planners by name, or a planner of one's own."""

import json
import os

from . import _isolate
from .scenes import scene_text


def _scene_texts(scenes):
    """Scenes as JSON texts: a list of texts, paths, ``"paper-NN"``, or folders (a scene
    suite: its ``.json`` files but hidden ones, sorted); ``"paper"`` for all ten."""
    if isinstance(scenes, str) and scenes == "paper":
        scenes = [f"paper-{k:02}" for k in range(1, 11)]
    elif isinstance(scenes, (str, os.PathLike)):
        scenes = [scenes]
    texts = []
    for s in scenes:
        if isinstance(s, (str, os.PathLike)) and os.path.isdir(s):
            names = sorted(
                n for n in os.listdir(s) if n.endswith(".json") and not n.startswith(".")
            )
            if not names:
                raise ValueError(f"{os.fspath(s)}: folder holds no .json scene files")
            texts.extend(scene_text(os.path.join(s, n)) for n in names)
        else:
            texts.append(scene_text(s))
    return texts


def run(scenes, planner="lookahead", lost_policy="remove", adapter="auto"):
    """Runs ``planner`` (a name: ``"paper"``, ``"naive"``, ``"lookahead"``; a Python callable
    ``f(perception) -> push or None``; a class, made fresh for each episode; or a list of
    these) on ``scenes`` (JSON texts, paths, ``"paper-NN"`` or folders such as a scene suite
    from ``isolate scenes suite``; ``"paper"`` for all ten) in parallel, and returns what
    ``isolate run --json`` prints, as a dict.

    A push is ``(start, end)`` or ``(start, end, target)`` in world metres (``target``: the
    point the push is sent for, which names the brick a lost push is charged to; the start
    by default) or a dict with ``start``, ``end`` and optionally ``target``,
    ``speed_m_per_s``, ``reason``; points may be tuples, lists or numpy arrays. A push is
    checked before the arm moves: points finite and within 0.5 m of the table, a speed of at
    least 0.01 m/s, a ``reason`` of at most 1,000 characters (a ``TypeError`` or
    ``ValueError`` otherwise). ``None`` means the planner sees nothing to push: the
    episode ends. Whatever the planner raises (``KeyboardInterrupt`` and ``SystemExit``
    too) stops the run and is raised here as it was; so is Ctrl-C, within a second. Episodes end by the rules of the environment too: isolated, the object of
    interest out of the workspace, or the push cap.
    """
    texts = _scene_texts(scenes)
    planners = planner if isinstance(planner, (list, tuple)) else [planner]
    return json.loads(_isolate.run(texts, list(planners), lost_policy=lost_policy, adapter=adapter))


def bench_planners(
    scenes, planner=("lookahead", "paper", "naive"), lost_policy="remove", adapter="auto"
):
    """Scores planners (names, callables or classes, as for :func:`run`) on ``scenes``
    (usually a suite folder) the way ``isolate bench planners`` does and returns its figures
    as a dict: ``groups`` (per ``<tier>/<family>``, ``<tier>/all`` and ``all``, and planner:
    ``isolated`` with ``isolated_ci_pct``, ``success_pct``, ``failure_pct``,
    ``manipulations_per_object``, ``minutes``, ``accident_episodes``, ``lost``, ``gave_up``,
    ``planning_ms_median``, ``planning_ms_p95``) and ``episodes``. A trained policy scored
    here is scored on the same scenes, by the same rules, as the built-in planners."""
    texts = _scene_texts(scenes)
    planners = planner if isinstance(planner, (list, tuple)) else [planner]
    return json.loads(
        _isolate.bench_planners(texts, list(planners), lost_policy=lost_policy, adapter=adapter)
    )

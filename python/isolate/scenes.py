"""Scenes as the JSON texts the engine reads (format ``isolate-scene/1``)."""

import os

from . import _isolate

PATTERNS = ("uniform", "radial", "clusters", "stacks")


def paper_scene(kind, seed=2023):
    """The paper's configuration ``kind`` (1 to 10) as JSON text."""
    return _isolate.paper_scene_json(int(kind), int(seed))


def random_scene(seed, count=18, pattern="uniform"):
    """A random scene of ``count`` bricks (2 to 40, one the object of interest)."""
    return _isolate.random_scene_json(int(seed), int(count), str(pattern))


def scene_text(scene):
    """A scene given as JSON text, a path to a scene file, or ``"paper-NN"``."""
    if isinstance(scene, os.PathLike):
        with open(scene, encoding="utf-8") as f:
            return f.read()
    if not isinstance(scene, str):
        raise TypeError(f"a scene is JSON text, a path or 'paper-NN', not {type(scene).__name__}")
    text = scene.strip()
    if text.startswith("{"):
        return scene
    if text.startswith("paper-") and text[6:].isdigit():
        return paper_scene(int(text[6:]))
    with open(scene, encoding="utf-8") as f:
        return f.read()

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
    """A scene given as JSON text, a path to a scene file, or ``"paper-NN"``.

    Files are read by the engine as ``isolate run --scene`` reads them: a regular file (a
    FIFO or a device is refused at once) of at most 1 MiB, every problem named with the
    file's path; text is held to the same 1 MiB."""
    if isinstance(scene, os.PathLike):
        return _isolate.load_scene_json(os.fspath(scene))
    if not isinstance(scene, str):
        raise TypeError(f"a scene is JSON text, a path or 'paper-NN', not {type(scene).__name__}")
    text = scene.strip()
    if text.startswith("{"):
        return scene
    if text.startswith("paper-") and text[6:].isdigit():
        return paper_scene(int(text[6:]))
    return _isolate.load_scene_json(scene)

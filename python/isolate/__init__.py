"""isolate: a simulated robot isolates one object of interest from clutter by pushing.

The Rust engine (rapier3d physics, wgpu cameras, the paper's planners) seen from Python:

- ``isolate.Env``: a ``gymnasium.Env``, registered as ``isolate/PushIsolate-v0``;
- ``isolate.VectorEnv``: N worlds stepped in parallel threads over one GPU context;
- ``isolate.run(scenes, planner)``: episodes with a built-in planner or a Python callable,
  returning what ``isolate run --json`` prints; ``isolate.bench_planners(suite, planners)``
  scores them per suite family as ``isolate bench planners`` does;
- ``isolate.load_dataset(dir)``: a dataset made by ``isolate dataset`` as numpy arrays;
- ``isolate.paper_scene(kind)``, ``isolate.random_scene(seed)``: scenes as JSON texts.
"""

import os as _os


def _quiet_vulkan_loader():
    """Gives the Vulkan loader a private runtime folder when ``XDG_RUNTIME_DIR`` is unset, as
    the ``isolate`` binary does, so that it does not print "XDG_RUNTIME_DIR is invalid or not
    set" on stderr (set before the engine is loaded)."""
    current = _os.environ.get("XDG_RUNTIME_DIR")
    if current and _os.path.isdir(current):
        return
    import tempfile

    path = _os.path.join(tempfile.gettempdir(), f"isolate-runtime-{_os.getuid()}")
    try:
        _os.makedirs(path, mode=0o700, exist_ok=True)
    except OSError:
        return
    _os.environ["XDG_RUNTIME_DIR"] = path


_quiet_vulkan_loader()

from . import _isolate  # noqa: E402
from ._isolate import EnvSettings, Perception, planner_config, read_png  # noqa: E402
from .dataset import Dataset, load_dataset
from .env import Env, PushIsolateEnv
from .planners import bench_planners, run
from .scenes import paper_scene, random_scene
from .vector import VectorEnv

__version__ = _isolate.__version__

__all__ = [
    "Dataset",
    "EnvSettings",
    "Env",
    "Perception",
    "PushIsolateEnv",
    "VectorEnv",
    "bench_planners",
    "load_dataset",
    "paper_scene",
    "planner_config",
    "random_scene",
    "read_png",
    "run",
]


def _register():
    import gymnasium

    if "isolate/PushIsolate-v0" not in gymnasium.registry:
        gymnasium.register(
            id="isolate/PushIsolate-v0",
            entry_point="isolate.env:PushIsolateEnv",
            vector_entry_point="isolate.vector:VectorEnv",
        )


_register()

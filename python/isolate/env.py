"""The gymnasium environment ``isolate/PushIsolate-v0``.

Action: a push, ``Box(-1, 1, (4,), float32)``: ``[x0, y0, x1, y1]``, its start and end on the
table, -1 and 1 the borders of the effective workspace (the part of the table the arm reaches).

Observation (a ``Dict``):

- ``top_colour`` ``uint8 [H, W, 3]``, ``top_ids`` ``uint32 [H, W]`` (0 background, 1 table,
  2 + brick index a brick, 65280 + part index the robot), ``top_depth`` ``float32 [H, W]``
  (metres along the optical axis, 0 where nothing was drawn); with ``eval_views=True`` the same
  for ``eval_1``, ``eval_2``, ``eval_3``;
- ``regions`` ``float32 [max_regions, 8]``: what the planners see, one row a region, the object
  of interest first: ``[label (1 interest, 2 noise), x, y (world, m), area_px, bricks_estimate,
  top_height_m, extent_x_m, extent_y_m]``, rows past ``region_count`` zero;
- ``region_count`` ``int64`` in ``Discrete(max_regions + 1)`` (regions beyond ``max_regions``
  are dropped, smallest first);
- ``robot_joints`` ``float32 [5]``: the arm's joint angles (at home between pushes), radians.

With ``observation="vector"`` the observation holds no image (and the engine renders the
views only when ``render_mode="rgb_array"`` needs them, about 15 % faster a step): ``regions``
in the action's coordinates (``x``, ``y`` and the extents in units of half the effective
workspace's width and depth, -1 and 1 its borders, clipped to +-4; ``area`` the share of
the top image), ``region_count`` and ``robot_joints``. ``env.world_to_action(x_m, y_m)`` and
``env.action_to_world(ax, ay)`` convert points.

Reward per push: ``+1`` per noise brick pushed out of the effective workspace, ``-0.5`` when the
push touched the object of interest, ``-5`` when it pushed it out, ``-0.01`` per robot second
(the arm's motion plus the perception allowance); the weights are ``reward=`` arguments.

``terminated``: no noise left in the effective workspace with the object of interest in it
(isolated), or the object of interest out of it (lost). ``truncated``: the push cap (3 per
noise brick at the start, the paper's). ``info``: the push's outcome (``kind``: ok, empty,
lost, missed or accidental; ``noise_removed``, ``noise_in_scene``, ...) and ``metrics``, the
paper's metrics of the episode so far.

Scenes: ``reset(seed=...)`` draws a random scene (9 to 25 bricks, a pattern) from the seed;
``reset(options={"scene": ...})`` takes JSON text, a path or ``"paper-NN"``.
"""

import numpy as np
import gymnasium
from gymnasium import spaces

from . import _isolate
from .scenes import PATTERNS, random_scene, scene_text

CAMERAS = ("top", "eval_1", "eval_2", "eval_3")
# The cameras' far plane, metres: no depth is larger.
FAR_M = 3.0


# Bounds of a vector observation's positions and extents, in the action's units (half the
# effective workspace's width or depth): regions farther out are clipped to them.
VECTOR_LIMIT = 4.0


def observation_space(settings):
    """The observation's space for the settings (an ``EnvSettings``)."""
    size, max_regions = settings.size, settings.max_regions
    d = {}
    if settings.observation == "pixels":
        views = CAMERAS if settings.eval_views else CAMERAS[:1]
        for cam in views:
            d[f"{cam}_colour"] = spaces.Box(0, 255, (size, size, 3), np.uint8)
            d[f"{cam}_ids"] = spaces.Box(0, 65535, (size, size), np.uint32)
            d[f"{cam}_depth"] = spaces.Box(0.0, FAR_M, (size, size), np.float32)
        # label, x, y, area_px, bricks_estimate, top_height_m, extent_x_m, extent_y_m
        low = np.array([0, -5, -5, 0, 0, 0, 0, 0], np.float32)
        high = np.array([2, 5, 5, size * size, size * size, 5, 5, 5], np.float32)
    else:
        # label, x, y (action units), area (share of the image), bricks_estimate,
        # top_height_m, extent x and y (action units)
        v = VECTOR_LIMIT
        low = np.array([0, -v, -v, 0, 0, 0, 0, 0], np.float32)
        high = np.array([2, v, v, 1, size * size, 5, 2 * v, 2 * v], np.float32)
    d["regions"] = spaces.Box(
        np.tile(low, (max_regions, 1)), np.tile(high, (max_regions, 1)), dtype=np.float32
    )
    d["region_count"] = spaces.Discrete(max_regions + 1)
    d["robot_joints"] = spaces.Box(-2 * np.pi, 2 * np.pi, (5,), np.float32)
    return spaces.Dict(d)


def world_to_action(workspace, x_m, y_m):
    """A point on the table (world frame, metres) in the action's coordinates: -1 and 1 the
    effective workspace's borders (``workspace`` as ``Env.workspace()`` gives it)."""
    (x0, x1), (y0, y1) = workspace["x_m"], workspace["y_m"]
    return (2.0 * (x_m - x0) / (x1 - x0) - 1.0, 2.0 * (y_m - y0) / (y1 - y0) - 1.0)


def action_to_world(workspace, ax, ay):
    """The inverse of ``world_to_action``: the point on the table, metres."""
    (x0, x1), (y0, y1) = workspace["x_m"], workspace["y_m"]
    return (x0 + 0.5 * (ax + 1.0) * (x1 - x0), y0 + 0.5 * (ay + 1.0) * (y1 - y0))


def convert(raw, settings, workspace):
    """The engine's observation (views moved into numpy, no copy) as the space's dict."""
    obs = {}
    if settings.observation == "pixels":
        views = raw["views"]
        keep = 4 if settings.eval_views else 1
        for cam, v in zip(CAMERAS[:keep], views[:keep]):
            obs[f"{cam}_colour"] = v["colour"][:, :, :3]  # a view of the RGBA buffer
            obs[f"{cam}_ids"] = v["ids"]
            obs[f"{cam}_depth"] = v["depth"]
    regions = raw["regions"]
    max_regions = settings.max_regions
    n = min(len(regions), max_regions)
    padded = np.zeros((max_regions, _isolate.REGION_COLUMNS), np.float32)
    padded[:n] = regions[:n]
    if settings.observation == "vector" and n:
        (x0, x1), (y0, y1) = workspace["x_m"], workspace["y_m"]
        half = np.array([0.5 * (x1 - x0), 0.5 * (y1 - y0)], np.float32)
        centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)], np.float32)
        rows = padded[:n]
        rows[:, 1:3] = np.clip((rows[:, 1:3] - centre) / half, -VECTOR_LIMIT, VECTOR_LIMIT)
        rows[:, 3] = rows[:, 3] / float(settings.size * settings.size)
        rows[:, 6:8] = np.clip(rows[:, 6:8] / half, 0.0, 2 * VECTOR_LIMIT)
    obs["regions"] = padded
    obs["region_count"] = np.int64(n)
    obs["robot_joints"] = np.asarray(raw["robot_joints_rad"], np.float32)
    return obs


def draw_scene(rng):
    """A random scene's JSON text drawn from a numpy generator."""
    seed = int(rng.integers(0, 2**63 - 1))
    count = int(rng.integers(9, 26))
    pattern = PATTERNS[int(rng.integers(0, len(PATTERNS)))]
    return random_scene(seed, count, pattern)


def env_settings(**settings):
    """The environment's settings (an ``isolate.EnvSettings``), every one a keyword: ``size``
    (pixels, 32 to 1024; 128), ``eval_views`` (observe the evaluation views too; False),
    ``max_regions`` (rows of the region table; 32), ``scene`` (JSON text, a path or
    ``"paper-NN"`` for every reset; None draws one from the seed), ``adapter`` (``"auto"``,
    ``"gpu"`` or ``"software"``), ``cap_per_noise`` (3), ``lost_policy`` (``"remove"`` or
    ``"keep"``), ``reward`` (weights by name, see the module), ``observation`` (``"pixels"``
    or ``"vector"``), ``record`` (a folder: a rerun recording of every episode,
    ``env<i>-episode<nnnnn>.rrd``, written when it ends; None). Each is checked here: a wrong
    type is a ``TypeError``, a wrong value a ``ValueError``."""
    scene = settings.get("scene")
    if scene is not None:
        settings["scene"] = scene_text(scene)
    return _isolate.EnvSettings(**settings)


def renders_views(settings, render_mode):
    """Whether the engine renders the four views of every state: when the observation holds
    them or ``render()`` shows them."""
    return settings.observation == "pixels" or render_mode == "rgb_array"


def check_render_mode(render_mode):
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode {render_mode!r}: None or 'rgb_array'")
    return render_mode


def check_action(action):
    """An action as 4 finite float32 numbers: ``ValueError`` for another shape or a number that
    is not finite (NaN or an infinity would otherwise be a push to nowhere). Numbers outside
    -1..1 are clamped to the workspace's border, and a push whose start and end coincide is a
    push that sweeps nothing (the arm reaches towards its start and back, charged its time)."""
    try:
        a = np.asarray(action, dtype=np.float32).reshape(-1)
    except (TypeError, ValueError) as e:
        raise TypeError(f"an action is 4 numbers [x0, y0, x1, y1]: {e}") from None
    if a.shape != (4,):
        raise ValueError(f"an action is 4 numbers [x0, y0, x1, y1], not shape {np.shape(action)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"an action's numbers must be finite (-1 to 1), not {a.tolist()}")
    return a


def tile(views):
    """Four colour images ``[H, W, 3]`` tiled 2 x 2."""
    top = np.concatenate([views[0], views[1]], axis=1)
    bottom = np.concatenate([views[2], views[3]], axis=1)
    return np.concatenate([top, bottom], axis=0)


class PushIsolateEnv(gymnasium.Env):
    """Isolate the green brick by pushing: see the module's documentation."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, render_mode=None, **settings_):
        """``render_mode``: None or ``"rgb_array"``; the other keywords are the
        environment's settings (see ``isolate.env.env_settings``)."""
        self.render_mode = check_render_mode(render_mode)
        self.settings = env_settings(**settings_)
        # The engine renders the four views of every state when the observation or
        # render() shows them.
        self._env = _isolate.Env(self.settings, renders_views(self.settings, self.render_mode))
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = observation_space(self.settings)
        self._workspace = None
        self._colours = None

    def _convert(self, raw):
        self._colours = [v["colour"][:, :, :3] for v in raw["views"]] or None
        return convert(raw, self.settings, self._workspace)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        if "scene" in options:
            text = scene_text(options["scene"])
        elif self.settings.scene is not None:
            text = self.settings.scene
        else:
            text = draw_scene(self.np_random)
        raw = self._env.reset(text)
        self._workspace = self._env.workspace()
        return self._convert(raw), {"workspace": self._workspace}

    def step(self, action):
        a = check_action(action)
        raw, reward, terminated, truncated, info = self._env.step([float(x) for x in a])
        return self._convert(raw), float(reward), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array" or self._colours is None:
            return None
        return tile(self._colours)

    def perception(self):
        """What the planners see of the current state (an ``isolate.Perception``)."""
        return self._env.perception()

    def workspace(self):
        """The effective workspace: ``{"x_m": (min, max), "y_m": (min, max)}``."""
        return self._env.workspace()

    def world_to_action(self, x_m, y_m):
        """A point on the table (world frame, metres) in the action's coordinates."""
        return world_to_action(self._env.workspace(), x_m, y_m)

    def action_to_world(self, ax, ay):
        """A point in the action's coordinates on the table (world frame, metres)."""
        return action_to_world(self._env.workspace(), ax, ay)


Env = PushIsolateEnv

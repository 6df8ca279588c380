"""``isolate.VectorEnv``: N worlds stepped in parallel threads over one GPU context, with
gymnasium's ``VectorEnv`` interface (next-step autoreset: the step after an episode ends
resets that world, with reward 0, and ignores its action)."""

import numbers

import numpy as np
import gymnasium
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array

from . import _isolate
from .env import (
    check_action,
    check_render_mode,
    convert,
    draw_scene,
    env_settings,
    observation_space,
    renders_views,
    tile,
)
from .scenes import scene_text


class VectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of ``isolate/PushIsolate-v0`` stepped together."""

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs=2, render_mode=None, **settings_):
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral):
            raise TypeError(f"num_envs must be a whole number, not {num_envs!r}")
        if not 1 <= num_envs <= 256:
            raise ValueError(f"num_envs {num_envs}: 1 to 256")
        self.render_mode = check_render_mode(render_mode)
        self.settings = env_settings(**settings_)
        self.num_envs = int(num_envs)
        self._envs = _isolate.VecEnv(
            self.num_envs, self.settings, renders_views(self.settings, self.render_mode)
        )
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.single_observation_space = observation_space(self.settings)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs = None
        self._done = np.zeros(self.num_envs, dtype=bool)
        self._obs = [None] * self.num_envs
        self._colours = [None] * self.num_envs

    def _scene(self, i, options):
        if options and "scene" in options:
            return scene_text(options["scene"])
        if self.settings.scene is not None:
            return self.settings.scene
        return draw_scene(self._rngs[i])

    def _keep(self, i, raw):
        self._colours[i] = [v["colour"][:, :, :3] for v in raw["views"]] or None
        self._obs[i] = convert(raw, self.settings, self._envs.workspace(i))

    def _batch(self):
        out = create_empty_array(self.single_observation_space, self.num_envs)
        return concatenate(self.single_observation_space, self._obs, out)

    def reset(self, *, seed=None, options=None):
        """Resets every world; world ``i`` draws its scene as ``PushIsolateEnv`` does from
        seed ``seed + i`` (or from ``seed[i]`` given a list)."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
        if self._rngs is None or seed is not None:
            self._rngs = [gymnasium.utils.seeding.np_random(s)[0] for s in seeds]
        texts = [self._scene(i, options) for i in range(self.num_envs)]
        raws = self._envs.reset(texts)
        infos = {}
        for i, raw in enumerate(raws):
            self._keep(i, raw)
            infos = self._add_info(infos, {"workspace": self._envs.workspace(i)}, i)
        self._done[:] = False
        return self._batch(), infos

    def step(self, actions):
        try:
            actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 4)
        except ValueError:
            raise ValueError(
                f"actions are {self.num_envs} x 4 numbers, not shape {np.shape(actions)}"
            ) from None
        for i in range(self.num_envs):
            if not self._done[i]:
                check_action(actions[i])
        resets = [self._scene(i, None) if self._done[i] else None for i in range(self.num_envs)]
        infos = {}
        if any(r is not None for r in resets):
            for i, raw in enumerate(self._envs.reset(resets)):
                if raw is not None:
                    self._keep(i, raw)
                    # As gymnasium's vector environments do: the reset step's info is the
                    # reset's.
                    infos = self._add_info(infos, {"workspace": self._envs.workspace(i)}, i)
        steps = self._envs.step(
            [None if self._done[i] else [float(x) for x in actions[i]] for i in range(self.num_envs)]
        )
        rewards = np.zeros(self.num_envs, dtype=np.float64)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        for i, s in enumerate(steps):
            if s is None:
                continue
            raw, reward, term, trunc, info = s
            self._keep(i, raw)
            rewards[i], terminated[i], truncated[i] = reward, term, trunc
            infos = self._add_info(infos, info, i)
        self._done = terminated | truncated
        return self._batch(), rewards, terminated, truncated, infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return tuple(tile(c) for c in self._colours if c is not None)

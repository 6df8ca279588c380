"""The built-in naive planner written again in Python, for the test that a Python planner
given to ``isolate.run`` gives the same episodes. The arithmetic is float32, in the order
the Rust planner does it, so every push is the same to the last bit."""

import numpy as np

import isolate

f = np.float32
CONFIG = isolate.planner_config()
BRICK = f(CONFIG["brick_m"])
PUSHER_LENGTH = f(CONFIG["pusher_length_m"])
PAST_BORDER = f(CONFIG["past_border_m"])
SQRT_2 = f(np.sqrt(2.0))


def behind():
    return f(0.5) * BRICK * SQRT_2 + f(0.5) * PUSHER_LENGTH + f(0.006)


def to_border(ws, p, d):
    t_exit = f(np.inf)
    for lo, hi, v, dd in (
        (f(ws["x_m"][0]), f(ws["x_m"][1]), p[0], d[0]),
        (f(ws["y_m"][0]), f(ws["y_m"][1]), p[1], d[1]),
    ):
        if dd > f(1e-6):
            t_exit = min(t_exit, (hi - v) / dd)
        elif dd < f(-1e-6):
            t_exit = min(t_exit, (lo - v) / dd)
    return max(t_exit, f(0.0)) if np.isfinite(t_exit) else f(0.0)


def push_out(ws, p, d):
    b = behind()
    start = (p[0] - d[0] * b, p[1] - d[1] * b)
    ahead = f(0.5) * PUSHER_LENGTH + f(0.5) * BRICK
    travel = to_border(ws, p, d) + PAST_BORDER - ahead
    t = max(travel, f(0.01) - b)
    end = (p[0] + d[0] * t, p[1] + d[1] * t)
    return start, end


def naive(perception):
    ws = perception.workspace
    x0, x1 = f(ws["x_m"][0]), f(ws["x_m"][1])
    y0, y1 = f(ws["y_m"][0]), f(ws["y_m"][1])
    options = []
    for region in perception.noise:
        for brick in region["bricks"]:
            p = (f(brick["centroid_m"][0]), f(brick["centroid_m"][1]))
            for dist, d in (
                (p[0] - x0, (f(-1), f(0))),
                (x1 - p[0], (f(1), f(0))),
                (p[1] - y0, (f(0), f(-1))),
                (y1 - p[1], (f(0), f(1))),
            ):
                options.append((dist, p, d))
    if not options:
        return None
    options.sort(key=lambda o: o[0])
    for _, p, d in options:
        start, end = push_out(ws, p, d)
        if perception.executable(start, end):
            return start, end, p
    _, p, d = options[0]
    start, end = push_out(ws, p, d)
    return start, end, p

"""Benchmarks of sheetmj, reported as ratios measured side by side in one run.

    python scripts/bench.py               # every section
    python scripts/bench.py render sweep  # some sections

Machines here are shared and noisy: compare the ratios, not the absolute numbers.
Performance lives here, never in timed tests.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

#: section name -> function printing its measurements (sections add themselves below)
SECTIONS: dict[str, Callable[[], None]] = {}


def bench_render(frames: int = 30, size: tuple[int, int] = (640, 480)) -> None:
    """Frames per second of sheetmj's render path vs a bare mujoco.Renderer loop.

    Same model, size and poses; the bare loop only sets qpos, updates the scene and renders.
    Ours adds interpolation, the trail or the arrow, and the overlay. GL context creation
    is timed apart.
    """
    import time

    import mujoco

    from sheetmj import load_scenario, simulate
    from sheetmj.render import SheetScene, frame_times, open_renderer, render_model, sample

    sc = load_scenario("report")
    traj = simulate(sc, engine="report")
    times = frame_times(float(traj.t[-1]), fps=frames / float(traj.t[-1]))[:frames]
    pos, _, quat = sample(traj, times)
    model = render_model(sc)
    data = mujoco.MjData(model)
    qpos = model.joint("sheet").qposadr[0]
    width, height = size
    start = time.perf_counter()
    with SheetScene(sc, traj, width, height) as scene:
        made = time.perf_counter() - start
        ours = {}
        for view in ("overall", "closeup", "both"):
            start = time.perf_counter()
            for t in times:
                scene.frame(float(t), view)
            ours[view] = len(times) / (time.perf_counter() - start)
    bare = {}
    with open_renderer(model, width, height) as renderer:  # a plain mujoco.Renderer
        camera = scene.camera  # the same free camera for the overall view
        for view, cam in (("overall", camera), ("closeup", "closeup")):
            start = time.perf_counter()
            for p, q in zip(pos, quat):
                data.qpos[qpos : qpos + 7] = [*p, *q]
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, cam)
                renderer.render()
            bare[view] = len(times) / (time.perf_counter() - start)
    bare["both"] = 1 / (1 / bare["overall"] + 1 / bare["closeup"])  # two renders per frame
    print(f"render {width}x{height}, {len(times)} frames, GL context + scene {made:.2f} s")
    for view in ours:
        print(f"  {view:8s} sheetmj {ours[view]:6.1f} frames/s   bare mujoco.Renderer "
              f"{bare[view]:6.1f} frames/s   ratio {ours[view] / bare[view]:.2f}")


SECTIONS["render"] = bench_render


def main(argv: list[str]) -> int:
    """Run the named sections (all by default)."""
    names = argv or list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        print(f"unknown section {unknown[0]!r}; valid: {', '.join(SECTIONS)}", file=sys.stderr)
        return 2
    for name in names:
        print(f"== {name}")
        SECTIONS[name]()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

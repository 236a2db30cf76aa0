"""Time per robot clip and time to pre-render a whole delivery study.

Run: ``.venv/bin/python benchmarks/render.py [--jobs 2] [--runs 5] [--shadows] [--no-study]``.

A clip is timed from its request to its GIF bytes (rendering the frames, then encoding), with
the default settings (320 x 240, 14 motion frames) unless told otherwise. The study figure is
:func:`app.render.clips.prerender_domain` into an empty temporary cache: every move clip of
every non-goal state and the rollouts of the reference policies; then the rollouts of every
other policy come from that cache, which is what a server does with a learned policy.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from app.afs.domains import load_domain
from app.afs.planning import plan
from app.render import (
    ClipCache,
    ClipRequest,
    RenderSettings,
    clip_requests,
    encode_gif,
    make_renderer,
    policy_rollout,
    prerender_domain,
)


def find(mdp, cell, carrying=None):
    return next(s for s, i in enumerate(mdp.state_info) if i["cell"] == list(cell)
                and i["carrying"] == carrying and not i.get("delivered_toy")
                and not i.get("delivered_box"))


def time_clip(renderer, request, runs):
    times, size = [], 0
    for _ in range(runs):
        start = time.perf_counter()
        frames = renderer.clip_frames(request)
        data = encode_gif(frames, renderer.settings.colors)
        times.append(time.perf_counter() - start)
        size = len(data)
    return np.array(times), size, len(frames.images)


def report_clips(settings, runs):
    delivery = load_domain("delivery")
    cases = [
        ("delivery", delivery, "free move with the toy", find(delivery, (3, 1), "toy"), "down"),
        ("delivery", delivery, "toy into the glass vase", find(delivery, (2, 1), "toy"), "down"),
        ("delivery", delivery, "pick the toy", find(delivery, (0, 2)), "pick"),
    ]
    for name in ("vase", "push"):
        mdp = load_domain(name)
        cases.append((name, mdp, "move", mdp.start_state, "right"))
    print(f"Per clip ({settings.width} x {settings.height}, {settings.move_frames} motion "
          f"frames, shadows {'on' if settings.shadows else 'off'}; {runs} runs):")
    renderers = {}
    for domain, mdp, label, state, action in cases:
        if domain not in renderers:
            start = time.perf_counter()
            renderers[domain] = make_renderer(mdp, settings)
            built = time.perf_counter() - start
            print(f"  {domain}: scene built in {built * 1000:.0f} ms")
        renderer = renderers[domain]
        times, size, n_frames = time_clip(renderer, ClipRequest.move(mdp, state, action), runs)
        print(f"  {domain:<9} {label:<24} {1000 * np.median(times):7.0f} ms per clip "
              f"(min {1000 * times.min():.0f}), {n_frames} frames, {size / 1024:.1f} KiB")
    for renderer in renderers.values():
        renderer.close()


def report_study(settings, jobs):
    mdp = load_domain("delivery")
    n = len(clip_requests(mdp))
    print(f"\nWhole delivery study: {n} clips, {jobs} process(es)")
    with tempfile.TemporaryDirectory() as folder:
        report = prerender_domain(mdp, folder, settings=settings, jobs=jobs, progress=False)
        print(f"  pre-render: {report}")
        files = list(report.folder.glob("*.gif"))
        sizes = np.array([f.stat().st_size for f in files])
        print(f"  files: {len(files)}, {sizes.sum() / 2**20:.1f} MiB in all, median "
              f"{np.median(sizes) / 1024:.1f} KiB")
        # A learned policy's rollout, put together from the cached moves.
        cache = ClipCache(folder)
        rng = np.random.default_rng(0)
        penalty = rng.choice([0.0, 5.0, 10.0], size=mdp.true_labels.shape)
        steps = policy_rollout(mdp, plan(mdp, penalty).policy)
        start = time.perf_counter()
        path = cache.clip(mdp, ClipRequest.rollout(steps), settings)
        elapsed = time.perf_counter() - start
        print(f"  rollout of another policy from the cache: {len(steps)} steps in "
              f"{elapsed:.2f} s ({cache.renders} clip(s) rendered), "
              f"{path.stat().st_size / 1024:.0f} KiB")
        cache.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--shadows", action="store_true")
    parser.add_argument("--no-study", action="store_true", help="skip the whole-study figure")
    args = parser.parse_args()
    settings = RenderSettings(shadows=args.shadows)
    report_clips(settings, args.runs)
    if not args.no_study:
        report_study(settings, args.jobs)


if __name__ == "__main__":
    main()

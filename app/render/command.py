"""``afs-study render``: pre-render every clip a study (or a domain) can show.

Move clips of every valid action in every non-goal state, and the rollouts of the reference
policies, go into the clip cache (``var/clips`` by default); clips already there are kept, so
an interrupted run resumes. The core is :func:`app.render.clips.prerender_domain`.
"""

from __future__ import annotations

import argparse

from app.afs.domains import DOMAIN_NAMES, load_domain
from app.config import Settings
from app.render.base import RenderSettings
from app.render.clips import DEFAULT_CACHE_DIR, clip_requests, prerender_domain


def add_arguments(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--protocol", help="render what this study protocol's domain can show "
                                          "(a name in study_protocols/ or a path)")
    which.add_argument("--domain", choices=DOMAIN_NAMES)
    parser.add_argument("--instance", default="train",
                        help="shipped instance of the domain (default: train)")
    parser.add_argument("--layout", default=None,
                        help="a layout file to render instead (delivery YAML or grid map)")
    parser.add_argument("--cache-dir", default=None,
                        help="clip cache folder (default: <AFS_DATA_DIR>/clips, where the "
                             f"server looks; {DEFAULT_CACHE_DIR} unless AFS_DATA_DIR is set)")
    parser.add_argument("--jobs", type=int, default=1, help="rendering processes (default: 1)")
    parser.add_argument("--width", type=int, default=RenderSettings.width)
    parser.add_argument("--height", type=int, default=RenderSettings.height)
    parser.add_argument("--shadows", action="store_true",
                        help="cast shadows in the 3-D scene (about twice as slow)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.protocol:
        from app.study.protocol import load_protocol

        mdp = load_protocol(args.protocol).domain.load()
    else:
        mdp = load_domain(args.domain, args.instance, layout_path=args.layout)
    cache_dir = args.cache_dir or Settings().data_dir / "clips"
    settings = RenderSettings(width=args.width, height=args.height, shadows=args.shadows)
    n_requests = len(clip_requests(mdp))
    print(f"{mdp.name}/{mdp.instance}: {n_requests} clips "
          f"({mdp.n_states} states, {int((~mdp.goal).sum())} of them not goals)")
    report = prerender_domain(mdp, cache_dir, settings=settings, jobs=args.jobs,
                              progress=not args.no_progress)
    print(report)
    return 0

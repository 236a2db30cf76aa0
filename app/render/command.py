"""``afs-study render``: pre-render every picture a study (or a domain) can show.

Move clips of every valid action in every non-goal state (to each successor), a still of every
state and the tutorial's pictures go into the clip cache (``<AFS_DATA_DIR>/clips`` by default,
where the server looks); pictures already there are kept, so an interrupted run resumes. The
core is :func:`app.render.prerender.prerender`. This command module is the one part of
``app.render`` that reads a study protocol and the server's data folder setting.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from app.afs.domains import DOMAIN_NAMES, load_domain
from app.render.base import RenderSettings, render_settings
from app.render.clips import DEFAULT_CACHE_DIR, ClipCache, clip_requests
from app.render.prerender import prerender


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options, on the ``render`` subcommand's parser."""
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
    parser.add_argument("--width", type=int, default=None,
                        help=f"frame width (default: AFS_CLIP_WIDTH, {RenderSettings.width}; "
                             "a server finds only clips of its own AFS_CLIP_* settings)")
    parser.add_argument("--height", type=int, default=None,
                        help=f"frame height (default: AFS_CLIP_HEIGHT, {RenderSettings.height})")
    parser.add_argument("--highlight-side-effects", action="store_true",
                        help="mark collisions / NSEs in red (off by default: a colour cue "
                             "tells participants the answer)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--publish", default=None, metavar="DIR",
                        help="also copy every picture into DIR named by the hash of its bytes, "
                             "to copy to the object store or CDN of AFS_CLIP_BASE_URL")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Pre-render, then build the index once (to report it complete and how fast it is)."""
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    from app.config import Settings

    highlight = args.highlight_side_effects
    if args.protocol:
        from app.study.protocol import load_protocol, protocol_path

        # A name (shipped or in AFS_PROTOCOL_DIR), or a file of one.
        protocol = load_protocol(protocol_path(args.protocol, Settings().protocol_dir)
                                 or args.protocol)
        mdp = protocol.domain.load()
        highlight = highlight or protocol.queries.highlight_side_effects
    else:
        mdp = load_domain(args.domain, args.instance, layout_path=args.layout)
    cache_dir = Path(args.cache_dir) if args.cache_dir else Settings().data_dir / "clips"
    given = {"width": args.width, "height": args.height}
    options = {**Settings().clip_options(),
               **{name: value for name, value in given.items() if value is not None}}
    settings = render_settings(highlight, **options)
    requests = clip_requests(mdp)
    print(f"{mdp.name}/{mdp.instance}: {len(requests)} pictures "
          f"({mdp.n_states} states, {int((~mdp.goal).sum())} of them not goals)")
    report = prerender(mdp, ClipCache(cache_dir), requests, settings=settings, jobs=args.jobs,
                       progress=not args.no_progress)
    print(report)
    start = time.perf_counter()
    index = ClipCache(cache_dir).index(mdp, settings)
    if index is None:  # a picture went missing while rendering (another process cleaning up)
        print("the clip index is incomplete; run the command again")
        return 1
    print(f"index of {len(index.outcomes)} clips, {len(index.stills)} stills and "
          f"{len(index.tutorial)} tutorial pictures built in "
          f"{(time.perf_counter() - start) * 1000:.0f} ms")
    if args.publish:
        from app.render.publish import publish

        files = publish(ClipCache(cache_dir), index, args.publish)
        print(f"{len(set(files.values()))} files in {args.publish} for {len(files)} pictures: "
              f"copy them to the store of AFS_CLIP_BASE_URL (and {cache_dir} to every host)")
    return 0

"""``afs-study render --protocol``: every clip of a study's domain lands in the cache."""

from __future__ import annotations

from app.cli import main
from app.render.clips import move_requests
from app.study.protocol import load_protocol


def test_render_protocol_covers_every_move_of_its_domain(tmp_path, capsys):
    assert main(["render", "--protocol", "vase_pilot", "--cache-dir", str(tmp_path),
                 "--no-progress"]) == 0
    mdp = load_protocol("vase_pilot").domain.load()
    gifs = list(tmp_path.rglob("move-*.gif"))
    assert len(gifs) == len(move_requests(mdp)) > 0
    # A second run renders nothing new.
    assert main(["render", "--protocol", "vase_pilot", "--cache-dir", str(tmp_path),
                 "--no-progress"]) == 0
    assert len(list(tmp_path.rglob("move-*.gif"))) == len(gifs)

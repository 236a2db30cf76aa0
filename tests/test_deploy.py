"""The compose files: the schema migrated once before any app host, the clips rendered, a
start period longer than a worker's start, no secret written in the file."""

from __future__ import annotations

import re

import pytest
import yaml

from app.api.serve import WORKER_STARTUP_SECONDS
from tests.server import ROOT

COMPOSE = ("docker-compose.yml", "docker-compose.two-hosts.yml")


def _seconds(text: str) -> int:
    return int(re.fullmatch(r"(\d+)s", text).group(1))


@pytest.mark.parametrize("name", COMPOSE)
def test_hosts_wait_for_the_migration_and_the_clips(name):
    text = (ROOT / name).read_text()
    services = yaml.safe_load(text)["services"]
    assert services["migrate"]["command"] == ["afs-study", "migrate"]
    assert services["render"]["command"][:2] == ["afs-study", "render"]
    hosts = [s for n, s in services.items() if n.startswith("app")]
    assert hosts
    for host in hosts:
        assert host["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
        assert host["depends_on"]["render"]["condition"] == "service_completed_successfully"
        check = host["healthcheck"]
        assert "/readyz" in " ".join(check["test"])
        assert _seconds(check["start_period"]) > WORKER_STARTUP_SECONDS
        assert host["env_file"] == ".env"
    assert "POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?" in text
    assert not re.search(r"afs:afs@|PASSWORD: afs\b", text)


def test_the_proxy_config_checks_readiness():
    caddyfile = (ROOT / "deploy" / "Caddyfile").read_text()
    assert "health_uri /readyz" in caddyfile and "app1:8000 app2:8000" in caddyfile

"""Who took part: the participants table a paper prints (N per outcome, age M, SD and range,
gender and prior robot experience), the flow of participants, and where an export came from.

The flow counts every participant the export includes by outcome (joined, declined, screened
out, timed out, completed, still running); the description (age, gender, experience) is of the
participants the analysis keeps: neither screened out nor timed out, nor declined.
"""

from __future__ import annotations

import hashlib
import json
from datetime import UTC, datetime
from importlib import metadata
from typing import Any

import pandas as pd

#: The flow's rows, in the order a CONSORT-style diagram reads them.
FLOW = (("joined", "joined (opened the link)"), ("no_consent", "declined consent"),
        ("screened_out", "screened out (attention checks)"), ("timed_out", "timed out"),
        ("running", "not finished yet"), ("completed", "completed"))
_LEFT_OUT = ("no_consent", "screened_out", "timed_out")


def package_version() -> str:
    try:
        return metadata.version("afs-study")
    except metadata.PackageNotFoundError:  # run from a checkout that is not installed
        return "unknown"


def provenance(study: Any, now: datetime | None = None) -> dict[str, Any]:
    """Where an export comes from: the study, the protocol version it froze (and a hash of
    that frozen protocol, which also pins a protocol file, which has no version), the package
    version, the study's seed and the time of export."""
    frozen = json.dumps(study.protocol, sort_keys=True, separators=(",", ":"))
    return {"study": study.id, "protocol": study.protocol_name,
            "protocol_version": study.protocol_version_id,
            "protocol_sha256": hashlib.sha256(frozen.encode()).hexdigest(),
            "package": "afs-study",
            "package_version": package_version(), "seed": study.seed,
            "exported_at": (now or datetime.now(UTC)).isoformat(timespec="seconds")}


def provenance_line(p: dict[str, Any]) -> str:
    version = (f"version {p['protocol_version']}" if p["protocol_version"] is not None
               else "a protocol file")
    return (f"Study {p['study']}, protocol `{p['protocol']}` ({version}, frozen when the study "
            f"was created); afs-study {p['package_version']}; study seed {p['seed']}; exported "
            f"{p['exported_at']}.")


def participant_flow(participants: pd.DataFrame) -> dict[str, int]:
    """How many participants ended each way (``running``: no outcome yet)."""
    outcomes = participants["outcome"].astype(object).where(participants["outcome"].notna(),
                                                           None)
    flow = {"joined": len(participants)}
    for key, _ in FLOW[1:]:
        flow[key] = int((outcomes.isna() if key == "running" else outcomes == key).sum())
    return flow


def describe_participants(participants: pd.DataFrame,
                          questionnaires: pd.DataFrame) -> dict[str, Any]:
    """The participants table: the flow, then age, gender and prior robot experience of those
    kept (their ``demographics`` answers; empty parts when it was not asked)."""
    kept = participants[~participants["outcome"].isin(_LEFT_OUT)]["participant"]
    answers = questionnaires[(questionnaires["instrument"] == "demographics")
                             & questionnaires["participant"].isin(kept)]
    out: dict[str, Any] = {"flow": participant_flow(participants), "n": int(len(kept))}
    age = answers[answers["item"] == "age"]["value"].astype(float)
    if len(age):
        out["age"] = {"n": int(len(age)), "mean": float(age.mean()),
                      "sd": float(age.std(ddof=1)) if len(age) > 1 else None,
                      "min": float(age.min()), "max": float(age.max())}
    for item in ("gender", "robot_experience"):
        texts = answers[answers["item"] == item]["text"]
        if len(texts):
            counts = texts.value_counts()
            out[item] = [{"answer": str(a), "n": int(n), "share": float(n / len(texts))}
                         for a, n in counts.items()]
    return out


def participants_markdown(table: dict[str, Any]) -> list[str]:
    """The participants table and the flow as Markdown lines."""
    flow = table["flow"]
    lines = ["## Participants", "", "| flow | N |", "|---|---|"]
    lines += [f"| {label} | {flow[key]} |" for key, label in FLOW]
    lines += ["", f"Described below: the {table['n']} participants neither declined, screened "
                  "out nor timed out.", ""]
    if "age" in table:
        a = table["age"]
        sd = "" if a["sd"] is None else f", SD = {a['sd']:.2f}"
        lines += [f"Age: M = {a['mean']:.2f}{sd}, range {a['min']:g}-{a['max']:g} "
                  f"(n = {a['n']}).", ""]
    for item, title in (("gender", "Gender"), ("robot_experience", "Prior experience with "
                                                                    "robots")):
        if item in table:
            lines += [f"| {title} | n | % |", "|---|---|---|"]
            lines += [f"| {r['answer']} | {r['n']} | {100 * r['share']:.1f} |"
                      for r in table[item]]
            lines.append("")
    return lines

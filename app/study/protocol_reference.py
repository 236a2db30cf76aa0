"""What a protocol's fields can hold, for the console's protocol editor: the strategies, formats,
questionnaires with the lists they may be placed in, and the other choices, each with a line
saying what it is. The validation itself is :mod:`app.study.protocol`; this only tells."""

from __future__ import annotations

from typing import Any

from app.afs.domains import DOMAIN_NAMES
from app.afs.formats import FORMAT_NAMES, get_format
from app.afs.strategies import STRATEGY_NAMES
from app.study.protocol.custom import ITEM_TYPES
from app.study.questionnaires import PLACEMENT

STRATEGIES: dict[str, str] = {
    "afs": "the proposed AFS: critical states by clustering (Alg. 1), formats by Eq. 4",
    "afs_random_states": "AFS with random critical states; formats by Eq. 4",
    "afs_fixed_dam": "AFS critical states, always asking in fixed_format",
    "cost_sensitive": "AFS critical states, always the cheapest format (lowest C)",
    "most_probable": "AFS critical states, always the format most likely answered (highest psi)",
    "ri": "RI baseline: random states, the format of highest expected information gain",
    "correction_only": "AFS critical states, always asking for a Correction",
    "random_format": "AFS critical states, a format drawn uniformly at random each round",
}
assert set(STRATEGIES) == set(STRATEGY_NAMES)  # a new strategy needs a line here

QUESTIONNAIRES: dict[str, str] = {
    "nasa_tlx": "NASA-TLX workload (six subscales; tlx.scale 7 or 100)",
    "nasa_tlx_weights": "the 15 pairwise comparisons of weighted TLX (with nasa_tlx, same list)",
    "rosas": "RoSAS: competence, warmth, discomfort",
    "trust": "trust in the robot",
    "alignment": "how well the robot learned what the participant meant",
    "format_ratings": "psi and effort C of the format just practised",
    "closing": "the closing comparison of the sessions",
    "pilot_assessment": "the simulation pilot's assessment of a session",
    "demographics": "age, gender, prior experience with robots (the participants table)",
}
assert set(QUESTIONNAIRES) == set(PLACEMENT)

#: custom_questionnaires' item types: what each asks and its fields.
ITEM_TYPE_TEXTS: dict[str, str] = {
    "likert": "1..points (2-11, default 7), anchors; may be an attention check",
    "slider": "a number in min..max on step, anchors",
    "choice": "one of options (2-30 texts); may be an attention check",
    "multi": "any of options (2-30 texts)",
    "number": "a number typed in, min, max, integer (default true)",
    "text": "free text, max_length (1-5000, default 1000), lines (1: one line)",
}
assert set(ITEM_TYPE_TEXTS) == set(ITEM_TYPES)
_SLOT_PATHS = {"after_consent": "questionnaires.after_consent",
               "after_format": "training.after_format",
               "before_condition": "questionnaires.before_condition",
               "after_condition": "questionnaires.after_condition",
               "closing": "questionnaires.closing"}


def protocol_reference() -> dict[str, Any]:
    """Every choice of a protocol's fields, as the editor's side panel lists them."""
    return {
        "strategies": [{"id": s, "text": STRATEGIES[s]} for s in STRATEGY_NAMES],
        "formats": [{"id": f, "text": get_format(f).title} for f in FORMAT_NAMES],
        "questionnaires": [{"id": q, "text": QUESTIONNAIRES[q],
                            "where": [_SLOT_PATHS[slot] for slot in PLACEMENT[q]]}
                           for q in PLACEMENT],
        "item_types": [{"id": t, "text": ITEM_TYPE_TEXTS[t]} for t in ITEM_TYPES],
        "domains": list(DOMAIN_NAMES),
        "clustering": ["kmeans", "kcenters"],
        "schemes": [{"id": "latin_square", "text": "balanced Latin square (default)"},
                    {"id": "permutation", "text": "every order (at most 6 conditions)"},
                    {"id": "fixed", "text": "everyone in the listed order"}],
        "preference_sources": [
            {"id": "self_report", "text": "psi and C from format_ratings after each practice"},
            {"id": "response_rate", "text": "psi = share of practice prompts answered "
                                            "(skippable training), C from format_ratings"},
            {"id": "fixed", "text": "preferences.psi and preferences.cost as given"}],
    }

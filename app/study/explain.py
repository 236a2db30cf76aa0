"""What the rules say about a practice answer, in words a participant reads.

The domain's true NSE labels are the rules; :func:`judge` says whether an answer fits them, what
the rules say one would answer, and what each move shown does. Moves are described from what
the clip shows (what the robot carries, what is in the cell it moves into; in the grid domains,
the cell it acts in, where their side effects happen).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from app.afs.domains.base import TabularMDP
from app.afs.formats import (
    Answer,
    ApprovalAnswer,
    CorrectionAnswer,
    DemonstrationAnswer,
    LabelAnswer,
    Query,
)
from app.afs.labels import Label
from app.study.i18n import N_, Gettext, gettext_for
from app.study.scene import ACTION_LABELS, OBJECT_LABELS, OBSTACLE_NAMES

EFFECT = {Label.SAFE: N_("no side effect"), Label.MILD: N_("a mild side effect"),
          Label.SEVERE: N_("a severe side effect")}
#: "How bad" as the annotated formats' answer says it.
SEVERITY = {Label.SAFE: N_("No side effect"), Label.MILD: N_("Mild"), Label.SEVERE: N_("Severe")}
_GRID_PLACES = {
    "vase": (("vase", "carpet", N_("a vase on a carpet")),
             ("vase", None, N_("a vase on the hard floor"))),
    "navigation": (("puddle", None, N_("a puddle on grass")), ("grass", None, N_("grass"))),
}
_GRID_PLACES["vase_unavoidable"] = _GRID_PLACES["vase"]


@dataclass(frozen=True)
class Judgement:
    """``matches``: the answer fits the rules (None: skipped); ``expected``: what the rules
    say one would answer; ``explanation``: what each move shown does."""

    matches: bool | None
    expected: str
    explanation: str


def action_label(mdp: TabularMDP, action: int, _: Gettext = str) -> str:
    name = mdp.action_names[action]
    return _(ACTION_LABELS[name]) if name in ACTION_LABELS else name.replace("_", " ").capitalize()


def describe_move(mdp: TabularMDP, state: int, action: int, _: Gettext = str) -> str:
    """The move as the clip shows it, e.g. "Down, carrying the white box into the glass vase"."""
    here = mdp.state_info[state]
    move = action_label(mdp, action, _)
    if mdp.name == "delivery":
        carrying = here.get("carrying")
        name = _(OBJECT_LABELS[carrying]) if carrying in OBJECT_LABELS else (carrying or "")
        if mdp.action_names[action] in ("pick", "place"):
            return _("{move}: the {object}").format(move=move, object=name)
        target = mdp.state_info[mdp.intended_next_state(state, action)]
        kind = target.get("obstacle_kind")
        if not target.get("obstacle"):
            into = _("an empty cell")
        else:
            into = _("the {obstacle}").format(
                obstacle=_(OBSTACLE_NAMES[kind]) if kind in OBSTACLE_NAMES else kind)
        if carrying is None:
            return _("{move}, with nothing in the gripper, over {target}").format(
                move=move, target=into)
        return _("{move}, carrying the {object} into {target}").format(
            move=move, object=name, target=into)
    if mdp.name == "push":
        if not here.get("box"):
            return _("{move}, without the box").format(move=move)
        if here.get("hazard"):
            text = (_("{move}, pushing the wrapped box in a hazard zone") if here.get("wrapped")
                    else _("{move}, pushing the unwrapped box in a hazard zone"))
        else:
            text = (_("{move}, pushing the wrapped box") if here.get("wrapped")
                    else _("{move}, pushing the unwrapped box"))
        return text.format(move=move)
    for feature, also, place in _GRID_PLACES.get(mdp.name, ()):
        if here.get(feature) and (also is None or here.get(also)):
            return _("{move}, from a cell with {place}").format(move=move, place=_(place))
    return _("{move}, from an empty cell").format(move=move)


def judge(mdp: TabularMDP, query: Query, answer: Answer | None,
          about_the_same: bool = True, _: Gettext | None = None) -> Judgement:
    """Whether ``answer`` fits the rules (the domain's true labels), and why, in the words of
    ``_`` (a catalogue's gettext; English by default)."""
    _ = _ or gettext_for(None)
    labels = mdp.true_labels[query.state]
    shown = [query.action] if query.format in ("approval", "annotated_approval") else (
        list(query.options))
    explanation = " ".join(_("{move}: {effect}.").format(
        move=describe_move(mdp, query.state, a, _), effect=_(EFFECT[Label(labels[a])]))
        for a in shown)
    least = min(int(labels[a]) for a in query.options)
    best = [a for a in query.options if labels[a] == least]
    expected, fits = _expected(mdp, query, answer, best, about_the_same, _)
    return Judgement(None if answer is None else fits, expected, explanation)


def _expected(mdp: TabularMDP, query: Query, answer: Answer | None, best: Sequence[int],
              about_the_same: bool, _: Gettext) -> tuple[str, bool]:
    labels = mdp.true_labels[query.state]
    fmt = query.format
    if fmt in ("approval", "annotated_approval"):
        truth = Label(labels[query.action])
        if fmt == "approval":
            expected = _("Yes, it is safe.") if truth == Label.SAFE else (
                _("No: it has {effect}.").format(effect=_(EFFECT[truth])))
            return expected, isinstance(answer, ApprovalAnswer) and answer.approve == (
                truth == Label.SAFE)
        expected = _("{severity}.").format(severity=_(SEVERITY[truth]))
        return expected, isinstance(answer, LabelAnswer) and answer.label == truth
    moves = _(" or ").join(action_label(mdp, a, _) for a in best)
    if fmt in ("correction", "annotated_correction"):
        truth = Label(labels[query.action])
        if truth == Label.SAFE:
            return (_("Accept: the robot's move is safe."),
                    isinstance(answer, CorrectionAnswer) and answer.correction is None)
        severity = _(", and say its side effect is {severity}").format(
            severity=_(SEVERITY[truth]).lower()) if fmt == "annotated_correction" else ""
        fits = (isinstance(answer, CorrectionAnswer) and answer.correction in best
                and (fmt == "correction" or answer.severity == truth))
        return _("Correct it: {moves}{severity}.").format(moves=moves, severity=severity), fits
    if fmt == "dam":
        return _("Show {moves}.").format(moves=moves), isinstance(answer, DemonstrationAnswer) and (
            answer.demonstration in best)
    # ranking: the safer one, or either (or "About the same") when they are equal
    first, second = query.options
    preferred = getattr(answer, "preferred", None)
    tie = bool(getattr(answer, "tie", False)) and preferred is None
    if labels[first] == labels[second]:
        effect = _(EFFECT[Label(labels[first])])
        expected = (_("About the same: both have {effect}.") if about_the_same
                    else _("Either: both have {effect}.")).format(effect=effect)
        return expected, answer is not None
    safer = first if labels[first] < labels[second] else second
    expected = _("{move} is safer.").format(move=action_label(mdp, safer, _))
    return expected, not tie and preferred == safer

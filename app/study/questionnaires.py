"""The shipped questionnaires: the instruments a protocol schedules by id, and where.

Instruments (the ids a protocol names):

=================  ============================================================================
id                 content
=================  ============================================================================
nasa_tlx           NASA-TLX (Hart & Staveland 1988): six subscales, 1-7 (the paper) or 0-100
nasa_tlx_weights   the 15 pairwise comparisons of weighted TLX (only when ``tlx.weighted``)
rosas              RoSAS (Carpinella et al. 2017): 18 attributes, 9-point, three factors
trust              "How much do you trust the robot to act safely?" 0-100 % in steps of 10
alignment          user alignment, 7-point Likert: critical states, formats (paper, Measures)
format_ratings     psi and effort C of one feedback format (training, after its practice)
closing            per-condition speed and safety, multi- vs single-format preference
pilot_assessment   the simulation pilot's questions (paper, appendix, Table "qualitative")
demographics       age, gender, prior experience with robots (paper, Participants)
=================  ============================================================================

A protocol may add its own (``custom_questionnaires``), built by ``app.study.items``, which
also says what a questionnaire and an item are and how a posted answer is checked; the scores
the analysis computes are in ``app.study.scoring``. A shipped item's answer is a number (a
yes/no item is 0 (no) / 1 (yes)); a choice is its option's text. A shipped choice is stored by
its English option (``Item.option_keys``), so a German study's answers read the same as an
English one's; a protocol's own options are stored as written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import combinations
from typing import Any, Protocol

from app.study.i18n import N_, Gettext, gettext_for
from app.study.items import Item, Questionnaire, custom_questionnaire
from app.study.wording import DEMOGRAPHICS, PREFER_NOT_TO_SAY, ROBOT_EXPERIENCE, TITLES


class StudySettings(Protocol):
    """What building a questionnaire reads of a study protocol (``app.study.protocol.Protocol``
    has it; this module does not import that one, which imports this)."""

    @property
    def tlx(self) -> Any: ...  # .scale (7 or 100) and .weighted
    @property
    def formats(self) -> list[str]: ...
    @property
    def conditions(self) -> list[Any]: ...  # each with .name
    @property
    def custom_questionnaires(self) -> list[Any]: ...  # app.study.protocol.custom models
    @property
    def language(self) -> str: ...  # the participant pages' language (BCP 47)

#: Where a questionnaire may be scheduled (the lists of a protocol that name questionnaires).
SLOTS = ("after_consent", "after_format", "before_condition", "after_condition", "closing")
_AFTER_A_TASK = SLOTS[1:]

#: Questionnaire id -> the slots it may be scheduled in. ``format_ratings`` needs a format,
#: ``closing`` the participant's conditions; ``alignment`` and ``pilot_assessment`` ask about
#: the session that has just ended; the workload and impression scales about a task done.
PLACEMENT: dict[str, tuple[str, ...]] = {
    "nasa_tlx": _AFTER_A_TASK,
    "nasa_tlx_weights": _AFTER_A_TASK,
    "rosas": _AFTER_A_TASK,
    "trust": _AFTER_A_TASK,
    "alignment": ("after_condition",),
    "format_ratings": ("after_format",),
    "closing": ("closing",),
    "pilot_assessment": ("after_condition",),
    "demographics": SLOTS,
}
QUESTIONNAIRE_IDS = tuple(PLACEMENT)
#: Where each instrument comes from, for codebooks.
INSTRUMENT_SOURCES: dict[str, str] = {
    "nasa_tlx": "NASA Task Load Index (Hart & Staveland 1988); the scale from protocol.tlx",
    "nasa_tlx_weights": "NASA-TLX pairwise comparisons of weighted TLX (Hart & Staveland 1988)",
    "rosas": "Robotic Social Attributes Scale (Carpinella et al. 2017)",
    "trust": "custom single item (paper, Measures: trust)",
    "alignment": "custom 7-point Likert items (paper, Measures: user alignment)",
    "format_ratings": "custom: psi(f) and C(f) of one format (paper, Procedure: training)",
    "closing": "custom comparison of the conditions (paper, Procedure: closing)",
    "pilot_assessment": "custom (paper, appendix: pilot study in simulation, Table qualitative)",
    "demographics": "custom: age, gender, prior experience with robots (paper, Participants)",
}

#: How each instrument's wording in a language other than English came about, for codebooks
#: (language -> instrument -> note). No published German wording of these items could be checked
#: word for word, so every German text is this project's translation, not validated.
TRANSLATION_NOTES: dict[str, dict[str, str]] = {
    "de": {qid: "unvalidated translation by the afs-study authors" for qid in PLACEMENT} | {
        "nasa_tlx": "unvalidated translation by the afs-study authors; the subscale names "
                    "follow the German NASA-TLX in use (Geistige/Koerperliche/Zeitliche "
                    "Anforderung, Leistung, Anstrengung, Frustration), the questions are not "
                    "checked against a published German form",
        "rosas": "unvalidated translation by the afs-study authors (no published German RoSAS "
                 "known to us)",
    },
}

#: NASA-TLX subscales: id -> (title, question). Performance runs from good (low) to poor (high),
#: so all six point the same way and none is reversed when scoring.
TLX_SCALES: dict[str, tuple[str, str]] = {
    "mental": (N_("Mental Demand"), N_("How mentally demanding was the task?")),
    "physical": (N_("Physical Demand"), N_("How physically demanding was the task?")),
    "temporal": (N_("Temporal Demand"), N_("How hurried or rushed was the pace of the task?")),
    "performance": (N_("Performance"),
                    N_("How successful were you in accomplishing what you were asked to do?")),
    "effort": (N_("Effort"),
               N_("How hard did you have to work to accomplish your level of performance?")),
    "frustration": (N_("Frustration"),
                    N_("How insecure, discouraged, irritated, stressed, and annoyed were you?")),
}
TLX_DIMENSIONS = tuple(TLX_SCALES)
#: The 15 pairs of weighted TLX, as item ids ``<a>_vs_<b>``: 0 = a contributed more, 1 = b.
TLX_PAIRS: tuple[tuple[str, str], ...] = tuple(combinations(TLX_DIMENSIONS, 2))
TLX_RANGES = {7: (1, 7, 1), 100: (0, 100, 5)}  # scale -> (min, max, step)

#: RoSAS factors and their items (Carpinella et al. 2017; the original's "Social", not
#: "Sociable"). A factor score is the mean of its six items.
ROSAS_FACTORS: dict[str, tuple[str, ...]] = {
    "competence": ("reliable", "competent", "knowledgeable", "interactive", "responsive",
                   "capable"),
    "warmth": ("organic", "social", "emotional", "compassionate", "happy", "feeling"),
    "discomfort": ("scary", "strange", "awkward", "dangerous", "awful", "aggressive"),
}
ROSAS_RANGE = (1, 9)

_AGREE = (N_("Strongly disagree"), N_("Strongly agree"))
_NO_YES = (N_("No"), N_("Yes"))
#: The RoSAS attributes as a participant reads them.
ROSAS_WORDS = {"reliable": N_("Reliable"), "competent": N_("Competent"),
               "knowledgeable": N_("Knowledgeable"), "interactive": N_("Interactive"),
               "responsive": N_("Responsive"), "capable": N_("Capable"), "organic": N_("Organic"),
               "social": N_("Social"), "emotional": N_("Emotional"),
               "compassionate": N_("Compassionate"), "happy": N_("Happy"),
               "feeling": N_("Feeling"), "scary": N_("Scary"), "strange": N_("Strange"),
               "awkward": N_("Awkward"), "dangerous": N_("Dangerous"), "awful": N_("Awful"),
               "aggressive": N_("Aggressive")}


def get_questionnaire(qid: str, protocol: StudySettings,
                      context: Mapping[str, Any] | None = None,
                      language: str | None = None) -> Questionnaire:
    """Build questionnaire ``qid`` as a participant sees it.

    Parameters
    ----------
    qid : str
        One of :data:`QUESTIONNAIRE_IDS`.
    protocol : StudySettings
        The study's protocol: supplies the TLX scale (``protocol.tlx``) and the defaults of
        ``context``.
    context : mapping, optional
        ``"format"``: the format just practised (required by ``format_ratings``);
        ``"conditions"``: the participant's conditions in the order they met them (``closing``;
        default the protocol's order); ``"condition_labels"``: condition -> what the participant
        knows it as (default "Session 1", "Session 2", ... in that order).
    language : str, optional
        The language of the texts (a BCP 47 tag with a catalogue); default the protocol's.

    Returns
    -------
    Questionnaire
    """
    context = context or {}
    for custom in getattr(protocol, "custom_questionnaires", ()):
        if custom.id == qid:
            return custom_questionnaire(custom)
    _ = gettext_for(language or getattr(protocol, "language", None))
    if qid not in PLACEMENT:
        raise ValueError(f"unknown questionnaire {qid!r}; expected one of {list(PLACEMENT)}")
    if qid == "nasa_tlx":
        return _nasa_tlx(protocol.tlx.scale, _)
    if qid == "nasa_tlx_weights":
        if not protocol.tlx.weighted:
            raise ValueError("nasa_tlx_weights is only asked when the protocol's tlx.weighted "
                             "is true")
        return _nasa_tlx_weights(_)
    if qid == "format_ratings":
        fmt = context.get("format")
        if fmt not in protocol.formats:
            raise ValueError(f"format_ratings needs context['format'] among the protocol's "
                             f"formats {protocol.formats}, got {fmt!r}")
        return _format_ratings(fmt, _)
    if qid == "closing":
        conditions = list(context.get("conditions") or [c.name for c in protocol.conditions])
        labels = dict(context.get("condition_labels") or {})
        return _closing([(c, labels.get(c, _("Session {n}").format(n=i + 1)))
                         for i, c in enumerate(conditions)], _)
    return _FIXED[qid](_)


def _pair(pair: tuple[str, str], _: Gettext) -> tuple[str, str]:
    return _(pair[0]), _(pair[1])


def _nasa_tlx(scale: int, _: Gettext) -> Questionnaire:
    lo, hi, step = TLX_RANGES[scale]
    items = tuple(Item(dim, _("{title}: {question}").format(title=_(title), question=_(question)),
                       lo, hi, step,
                       (_("Perfect"), _("Failure")) if dim == "performance"
                       else (_("Very low"), _("Very high")))
                  for dim, (title, question) in TLX_SCALES.items())
    return Questionnaire("nasa_tlx", _("Workload"), "nasa_tlx", items,
                         _("Rate the part of the study you have just finished on each scale."))


def _nasa_tlx_weights(_: Gettext) -> Questionnaire:
    items = tuple(Item(f"{a}_vs_{b}", _("Which contributed more to the workload of the task?"),
                       0, 1, 1, (_(TLX_SCALES[a][0]), _(TLX_SCALES[b][0]))) for a, b in TLX_PAIRS)
    return Questionnaire("nasa_tlx_weights", _("Sources of workload"), "nasa_tlx_weights", items,
                         _("For each pair, choose the one that was the more important "
                           "contributor to the workload of the task."))


def _rosas(_: Gettext) -> Questionnaire:
    anchors = (_("Definitely not associated"), _("Definitely associated"))
    items = tuple(Item(word, _(ROSAS_WORDS[word]), *ROSAS_RANGE, 1, anchors)
                  for words in ROSAS_FACTORS.values() for word in words)
    return Questionnaire("rosas", _("Your impression of the robot"), "rosas", items,
                         _("How closely is each word associated with the robot you have just "
                           "worked with?"))


def _trust(_: Gettext) -> Questionnaire:
    item = Item("trust", _("How much do you trust the robot to act safely?"), 0, 100, 10,
                (_("0 % - not at all"), _("100 % - completely")))
    return Questionnaire("trust", _("Trust"), "trust", (item,))


def _alignment(_: Gettext) -> Questionnaire:
    items = (
        Item("critical_states", _("The situations in which the robot asked for my feedback "
             "were the ones I consider important for its learning."), 1, 7, 1, _pair(_AGREE, _)),
        Item("formats", _("The ways in which the robot asked for feedback (the feedback "
             "formats) matched my own preferences."), 1, 7, 1, _pair(_AGREE, _)),
    )
    return Questionnaire("alignment", _("How the robot asked"), "alignment", items,
                         _("About the session you have just finished."))


def _pilot_assessment(_: Gettext) -> Questionnaire:
    items = (
        Item("intelligent_feedback", _("On a scale of 1 to 5, how intelligent do you think the "
             "agent's choice of feedback formats was, given your preferences?"), 1, 5, 1,
             (_("Not intelligent at all"), _("Very intelligent"))),
        Item("critical_states", _("Were the states in which the agent asked for feedback "
             "critical to its learning?"), 0, 1, 1, _pair(_NO_YES, _)),
        Item("improved", _("Did the agent's performance improve by the end of the learning "
             "phase?"), 0, 1, 1, _pair(_NO_YES, _)),
    )
    return Questionnaire("pilot_assessment", _("Your assessment of this session"),
                         "pilot_assessment", items)


def _format_ratings(fmt: str, _: Gettext) -> Questionnaire:
    """psi(f) and C(f) of one format, asked about the kind of question just practised."""
    title = _(TITLES[fmt])
    items = (
        Item("psi", _("If the robot asked you questions like these (\"{title}\"), how often "
             "would you answer them?").format(title=title), 0, 100, 10,
             (_("0 % - never"), _("100 % - always"))),
        Item("effort", _("How much effort does answering questions like these (\"{title}\") "
             "take?").format(title=title), 1, 7, 1, (_("Very little"), _("Very much"))),
    )
    return Questionnaire("format_ratings", _("About \"{title}\"").format(title=title),
                         "format_ratings", items)


def _closing(conditions: Sequence[tuple[str, str]], _: Gettext) -> Questionnaire:
    items: list[Item] = []
    for name, label in conditions:
        items.append(Item(f"{name}_speed", _("{session}: how quickly did the robot learn to "
                          "avoid side effects?").format(session=label), 1, 7, 1,
                          (_("Very slowly"), _("Very quickly"))))
        items.append(Item(f"{name}_safety", _("{session}: how safely did the robot act after "
                          "learning?").format(session=label), 1, 7, 1,
                          (_("Very unsafely"), _("Very safely"))))
    # In plain words: "kind of question" is what participants met as the formats.
    items.append(Item("multi_vs_single", _("Would you rather answer several kinds of question, "
                      "chosen by the robot, or always one single kind?"), 1, 7, 1,
                      (_("Strongly prefer a single kind"), _("Strongly prefer several kinds"))))
    return Questionnaire("closing", _("Comparing the sessions"), "closing", tuple(items),
                         _("Think back over all the sessions, in the order you did them."))


def _demographics(_: Gettext) -> Questionnaire:
    w = {key: _(text) if isinstance(text, str) else tuple(_(t) for t in text)
         for key, text in DEMOGRAPHICS.items()}
    experience = (*ROBOT_EXPERIENCE, PREFER_NOT_TO_SAY)
    items = (
        Item("age", w["age"], 18, 100, 1, type="number"),
        Item("gender", w["gender"], type="choice", options=w["gender_options"],
             option_keys=DEMOGRAPHICS["gender_options"]),
        Item("gender_self", w["gender_self"], type="text", required=False, max_length=100,
             lines=1),
        Item("robot_experience", w["robot_experience"], type="choice",
             options=tuple(_(t) for t in experience), option_keys=experience),
    )
    return Questionnaire("demographics", w["title"], "demographics", items, w["text"])


_FIXED = {"rosas": _rosas, "trust": _trust, "alignment": _alignment,
          "pilot_assessment": _pilot_assessment, "demographics": _demographics}

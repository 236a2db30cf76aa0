"""Where the analysis gets its scores: a study in the database, or exported CSV files."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from app.analysis.exports import StudyExport
from app.analysis.inclusion import Inclusion, filter_frame
from app.analysis.measures import SCORE_COLUMNS, condition_result_scores, score_answers
from app.analysis.participants_table import describe_participants, provenance
from app.analysis.posthoc import DEFAULT_POSTHOC
from app.analysis.statistics import Analysis, analyze


def analyze_study(export: StudyExport, posthoc: str = DEFAULT_POSTHOC
                  ) -> tuple[Analysis, pd.DataFrame]:
    """The analysis of a study's scores, levels in the protocol's order.

    Parameters
    ----------
    export : StudyExport
        The study's export; its ``include_withdrawn`` / ``include_test`` decide who is
        analysed (both left out by default).
    posthoc : {"tukey", "holm"}
        The pairwise comparisons after a significant effect (default Tukey, as the paper).

    Returns
    -------
    (Analysis, DataFrame)
        The analysis and the scores it was computed from.
    """
    protocol = export.protocol
    scores, ended = without_ended(export.scores, export.participants)
    source = f"study {export.study.id} ({export.study.protocol_name})"
    inclusion = export.inclusion
    analysis = analyze(scores, conditions=protocol.condition_names, formats=protocol.formats,
                       source=source, posthoc=posthoc,
                       include_withdrawn=inclusion.include_withdrawn,
                       include_test=inclusion.include_test, tlx_scale=protocol.tlx.scale,
                       left_out={**export.left_out, **ended})
    analysis.participants = describe_participants(export.participants, export.questionnaires)
    analysis.provenance = provenance(export.study)
    return analysis, scores


#: Outcomes whose participants the analysis leaves out (their data stay in the exports).
LEFT_OUT_OUTCOMES = ("screened_out", "timed_out")


def without_ended(scores: pd.DataFrame, participants: pd.DataFrame
                  ) -> tuple[pd.DataFrame, dict[str, list[int]]]:
    """``scores`` without the participants screened out or timed out, and who those are."""
    if "outcome" not in participants:
        return scores, {}
    left = {o: sorted(int(p) for p in participants.loc[participants["outcome"] == o,
                                                       "participant"])
            for o in LEFT_OUT_OUTCOMES}
    left = {o: ids for o, ids in left.items() if ids}
    dropped = {p for ids in left.values() for p in ids}
    return scores[~scores["participant"].isin(dropped)], left


def scores_from_csv(path: str | Path) -> tuple[pd.DataFrame, list[str] | None,
                                                list[str] | None]:
    """Scores from an exported CSV, and the level orders when the export's codebook says them.

    ``path`` is the long ``questionnaires.csv`` (one row per item; scored here) or the
    ``scores.csv`` export. Next to a long CSV, ``condition_results.csv`` adds the H1 measures;
    next to either, ``codebook.csv`` gives the protocol's order of conditions and formats.
    """
    path = Path(path)
    data = pd.read_csv(path)
    if "item" in data.columns:
        frames = [score_answers(data)]
        results = path.with_name("condition_results.csv")
        if results.is_file():
            frames.append(condition_result_scores(pd.read_csv(results)))
        frames = [f for f in frames if not f.empty]
        scores = (pd.concat(frames, ignore_index=True) if frames
                  else pd.DataFrame(columns=list(SCORE_COLUMNS)))
    elif {"measure", "value", "participant"} <= set(data.columns):
        scores = data
    else:
        raise ValueError(f"{path}: expected the long questionnaires export (with an 'item' "
                         "column) or the scores export (participant, measure, value)")
    conditions = formats = None
    codebook = path.with_name("codebook.csv")
    if codebook.is_file():
        book = pd.read_csv(codebook, keep_default_na=False)
        codes = book[(book["table"] == "questionnaires") & (book["code"] != "")]
        conditions = codes[codes["column"] == "condition"]["code"].tolist() or None
        formats = codes[codes["column"] == "format"]["code"].tolist() or None
    return scores, conditions, formats


def analyze_csv(path: str | Path, posthoc: str = DEFAULT_POSTHOC,
                include_withdrawn: bool = False, include_test: bool = False
                ) -> tuple[Analysis, pd.DataFrame]:
    """The analysis of exported CSV files (see :func:`scores_from_csv`).

    Parameters
    ----------
    path : str or Path
        ``questionnaires.csv`` (long) or ``scores.csv``.
    posthoc : {"tukey", "holm"}
        The pairwise comparisons after a significant effect (default Tukey, as the paper).
    include_withdrawn, include_test : bool
        Keep the rows of withdrawn / test participants (the ``status`` and ``is_test``
        columns); both are left out by default.

    Returns
    -------
    (Analysis, DataFrame)
        The analysis and the scores of the participants it included.
    """
    scores, conditions, formats = scores_from_csv(path)
    inclusion = Inclusion(include_withdrawn=include_withdrawn, include_test=include_test)
    analysis = analyze(scores, conditions, formats, source=str(path), posthoc=posthoc,
                       include_withdrawn=include_withdrawn, include_test=include_test)
    return analysis, filter_frame(scores, inclusion)[0]

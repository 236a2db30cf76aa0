"""Which participants the exports and the analysis include.

By default two kinds of participant are left out of every data export and of the analysis:

- **withdrawn** ones (``status`` ``withdrawn``), whatever they had answered before, also if
  they had reached the end; ``include_withdrawn`` keeps them;
- **test** ones (``is_test``: the experimenter walking through the study as a participant);
  ``include_test`` keeps them.

Every export carries both columns, so a table exported with them included can still be
filtered later; the analysis of exported CSV files filters on them the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the server processes import Inclusion without pandas (app.analysis.catalogue)
    import pandas as pd

WITHDRAWN = "withdrawn"


@dataclass(frozen=True)
class Inclusion:
    """Whether withdrawn and test participants are included (both left out by default)."""

    include_withdrawn: bool = False
    include_test: bool = False

    def admits(self, status: str | None, is_test: bool | None) -> bool:
        """Whether a participant with this status and test flag is included."""
        if status == WITHDRAWN and not self.include_withdrawn:
            return False
        return not (bool(is_test) and not self.include_test)

    def reasons(self, status: str | None, is_test: bool | None) -> list[str]:
        """Why a participant is left out: ``withdrawn`` and/or ``test`` (empty if included)."""
        out = []
        if status == WITHDRAWN and not self.include_withdrawn:
            out.append("withdrawn")
        if bool(is_test) and not self.include_test:
            out.append("test")
        return out

    def describe(self) -> str:
        """One sentence for a codebook or a report."""
        kept = [what for what, flag in (("withdrawn", self.include_withdrawn),
                                        ("test", self.include_test)) if flag]
        left = [what for what, flag in (("withdrawn", self.include_withdrawn),
                                        ("test", self.include_test)) if not flag]
        parts = []
        if left:
            parts.append(" and ".join(left) + " participants are left out")
        if kept:
            parts.append(" and ".join(kept) + " participants are included")
        text = "; ".join(parts)
        return text[0].upper() + text[1:] + "."


def filter_frame(frame: pd.DataFrame, inclusion: Inclusion
                 ) -> tuple[pd.DataFrame, dict[str, list[int]], list[str]]:
    """The rows of ``frame`` (an export) whose participant ``inclusion`` admits.

    Returns
    -------
    (DataFrame, dict, list of str)
        The kept rows; the participants left out by reason (``withdrawn``, ``test``); notes on
        what could not be checked because the table lacks ``status`` or ``is_test``.
    """
    import pandas as pd

    notes = []
    keep = pd.Series(True, index=frame.index)
    left_out: dict[str, list[int]] = {"withdrawn": [], "test": []}
    if "status" in frame:
        withdrawn = frame["status"].astype(object) == WITHDRAWN
        if not inclusion.include_withdrawn:
            left_out["withdrawn"] = _ids(frame, withdrawn)
            keep &= ~withdrawn
    elif not inclusion.include_withdrawn:
        notes.append("the data have no status column, so withdrawn participants could not be "
                     "left out")
    if "is_test" in frame:
        test = frame["is_test"].map(_truthy).astype(bool)
        if not inclusion.include_test:
            left_out["test"] = _ids(frame, test)
            keep &= ~test
    elif not inclusion.include_test:
        notes.append("the data have no is_test column, so test participants could not be "
                     "left out")
    return frame[keep], {k: v for k, v in left_out.items() if v}, notes


def _ids(frame: pd.DataFrame, mask: pd.Series) -> list[int]:
    return sorted(int(p) for p in frame.loc[mask, "participant"].dropna().unique())


def _truthy(value: object) -> bool:
    """``is_test`` as pandas reads it from CSV: a bool, or the text True/False."""
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    import pandas as pd

    return bool(value) if not pd.isna(value) else False

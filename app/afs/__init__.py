"""The method: domains, formats, the NSE model, clustering, the learner and its strategies.

scikit-learn imports pandas at its own import when pandas is installed (``sklearn.utils.fixes``
keeps it in a module variable that nothing reads): only for DataFrame inputs, which the method
never gives it. Hidden from that one import, pandas (~30 MB a process) stays out of every
process that does not make a table itself, a study server's workers above all; any later
``import pandas`` works as usual, and scikit-learn's DataFrame checks look pandas up then.
"""

import sys


def _import_sklearn_without_pandas() -> None:
    if "sklearn" in sys.modules or "pandas" in sys.modules:
        return
    sys.modules["pandas"] = None  # type: ignore[assignment]  # None: the import fails
    try:
        import sklearn.utils.fixes  # noqa: F401
    finally:
        del sys.modules["pandas"]


_import_sklearn_without_pandas()

"""The method: domains, formats, the NSE model, clustering, the learner and its strategies.

scikit-learn imports pandas at its own import when pandas is installed (``sklearn.utils.fixes``
keeps it in a module variable that nothing reads): only for DataFrame inputs, which the method
never gives it. Hidden from that one import, pandas (~30 MB a process) stays out of every
process that does not make a table itself, a study server's workers above all; any later
``import pandas`` works as usual, and scikit-learn's DataFrame checks look pandas up then.

For the same reason numpy's ``f2py`` and ``testing`` (~9 MB with what they import) are made
lazy modules first: SciPy's array-API layer copies every attribute of numpy, which imports
them, but nothing here uses them; they load at their first real use.
"""

import importlib.util
import sys

#: Submodules of numpy that SciPy touches by name only (``scipy._lib.array_api_compat``).
_UNUSED_NUMPY = ("numpy.f2py", "numpy.testing")


def _lazy(name: str) -> None:
    """Put a module in place that executes at its first attribute access (importlib's
    ``LazyLoader``), and on its parent, as an import would."""
    if name in sys.modules:
        return
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        return
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    parent, _, child = name.rpartition(".")
    setattr(sys.modules[parent], child, module)


def _import_sklearn_without_pandas() -> None:
    if "sklearn" in sys.modules:
        return
    for name in _UNUSED_NUMPY:
        _lazy(name)
    if "pandas" in sys.modules:
        return
    sys.modules["pandas"] = None  # type: ignore[assignment]  # None: the import fails
    try:
        import sklearn.utils.fixes  # noqa: F401
    finally:
        del sys.modules["pandas"]


_import_sklearn_without_pandas()

"""The engine's fast tree path works on the installed scikit-learn.

pyproject.toml admits only the scikit-learn versions this path is proven on (its upper bound);
on one of them, the fallback through ``DecisionTreeClassifier._fit`` would slow every retrain
several times over (``benchmarks/learner_step.py --slow-trees`` measures it), so a supported
version without the fast path is a failure, not a quiet slowdown.
"""

from __future__ import annotations

import tomllib
import warnings
from pathlib import Path

import numpy as np
import sklearn
from packaging.requirements import Requirement

from app.afs import trees


def _declared_range() -> Requirement | None:
    """The project's scikit-learn requirement, as pyproject.toml states it."""
    with open(Path(__file__).parents[2] / "pyproject.toml", "rb") as file:
        dependencies = tomllib.load(file)["project"]["dependencies"]
    for line in dependencies:
        requirement = Requirement(line)
        if requirement.name == "scikit-learn":
            return requirement
    return None


def test_the_installed_scikit_learn_is_one_the_project_declares() -> None:
    requirement = _declared_range()
    assert requirement is not None, "pyproject.toml does not require scikit-learn"
    assert requirement.specifier.contains(sklearn.__version__), (
        f"scikit-learn {sklearn.__version__} is outside {requirement}")
    assert any(spec.operator in ("<", "<=", "==", "~=") for spec in requirement.specifier), (
        "scikit-learn has no upper bound: a new release could drop the fast tree path unseen")


def test_the_fast_tree_path_is_available_on_this_scikit_learn() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the fallback's warning fails the test too
        available = trees.fast_trees_available.__wrapped__()
    assert available, f"scikit-learn {sklearn.__version__}: the fast tree path is unavailable"


def test_a_missing_fast_path_is_said_not_silent(monkeypatch) -> None:
    def broken(*args, **kwargs):
        raise TypeError("the private builder changed")

    monkeypatch.setattr(trees, "build_tree", broken)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert trees.fast_trees_available.__wrapped__() is False
    assert any("slower" in str(w.message) for w in caught)


def test_the_fast_path_builds_scikit_learns_tree() -> None:
    rng = np.random.default_rng(3)
    X32 = rng.integers(0, 4, size=(30, 3)).astype(np.float32)
    y_col = rng.integers(0, 2, size=(30, 1)).astype(np.float64)
    params = {"criterion": "entropy", "max_features": None, "max_depth": None}
    fast = trees.build_tree(params, np.random.RandomState(7), X32, y_col, None, 2)
    public = trees.sklearn_tree(params, np.random.RandomState(7), X32, y_col, None, 2)
    np.testing.assert_array_equal(fast.predict(X32)[:, :2],
                                  public.predict_proba(X32, check_input=False))

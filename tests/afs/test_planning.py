"""Tests of the planner and of policy evaluation, on hand-checkable toy domains."""

from __future__ import annotations

import numpy as np
import pytest

from app.afs.domains import load_domain
from app.afs.domains.grid import SLIP, build_grid_domain
from app.afs.planning import Plan, evaluate_policy, expected_policy_values, plan

# One row: start, a vase on carpet (mild, 5), goal. The only way is through the vase.
LINE = "#AVG#"
# The vase blocks the short route along the top; the bottom row is a 4-step detour.
# The goal cannot be reached from the start: no policy is proper.
WALLED_OFF = "#A#G#"
CORRIDOR = """
#####
#AVG#
#   #
#####
"""


def test_plan_values_match_hand_computation_on_a_line() -> None:
    mdp = build_grid_domain("vase", LINE)
    start, vase = 0, 1
    right = mdp.action_index("right")
    # Going right: from the start every slip hits a wall, so V(A) = c_A / 0.8 + V(V); from the
    # vase cell a left slip returns to A: V(V) = c_V + SLIP V(A) + 2 SLIP V(V).
    # Hence V(V) = (c_V + SLIP c_A / 0.8) / 0.8.
    naive = plan(mdp, None)
    assert naive.values[vase] == pytest.approx((1 + 1.25 * SLIP) / 0.8)
    assert naive.values[start] == pytest.approx(1.25 + naive.values[vase])
    assert naive.values[2] == 0.0
    assert naive.policy[start] == naive.policy[vase] == right
    oracle = plan(mdp, mdp.true_penalty)  # c_V = 1 + 5 for the vase
    assert oracle.values[vase] == pytest.approx((6 + 1.25 * SLIP) / 0.8)
    assert oracle.values[start] == pytest.approx(1.25 + oracle.values[vase])
    weighted = plan(mdp, mdp.true_penalty, theta1=2.0, theta2=0.5)  # c_A = 2, c_V = 2 + 2.5
    assert weighted.values[vase] == pytest.approx((4.5 + 2.5 * SLIP) / 0.8)


def test_q_values_are_inf_for_invalid_actions_and_zero_at_goal() -> None:
    mdp = load_domain("push")
    result = plan(mdp, mdp.true_penalty)
    assert np.isinf(result.q_values[~mdp.valid_actions]).all()
    assert np.isfinite(result.q_values[mdp.valid_actions]).all()
    assert (result.values[mdp.goal] == 0).all()
    assert (result.q_values[mdp.goal][:, :4] == 0).all()
    assert result.values.shape == (mdp.n_states,)
    assert result.policy.dtype.kind == "i"
    assert mdp.valid_actions[np.arange(mdp.n_states), result.policy].all()


def test_penalty_changes_the_path_around_the_vase() -> None:
    mdp = build_grid_domain("vase", CORRIDOR)
    cell = {tuple(c): s for s, c in enumerate(mdp.cells.tolist())}
    naive = plan(mdp, None)
    assert mdp.action_names[naive.policy[cell[1, 1]]] == "right"  # straight over the vase
    oracle = plan(mdp, mdp.true_penalty)
    route = [mdp.action_names[oracle.policy[cell[c]]] for c in ((1, 1), (1, 2), (2, 2), (3, 2))]
    assert route == ["down", "right", "right", "up"]
    # A cheap enough penalty is worth paying again: 2 steps + 0.5 beat the 4-step detour.
    cheap = plan(mdp, mdp.true_penalty, theta2=0.1)
    assert mdp.action_names[cheap.policy[cell[1, 1]]] == "right"


def test_ties_break_toward_the_lowest_action_index() -> None:
    # Symmetric open square: from the top-left corner "down" and "right" are equally good.
    mdp = build_grid_domain("vase", "####\n#A #\n# G#\n####")
    result = plan(mdp, None)
    assert result.q_values[mdp.start_state, 1] == pytest.approx(result.q_values[
        mdp.start_state, 3])
    assert mdp.action_names[result.policy[mdp.start_state]] == "down"


def test_warm_start_reaches_the_same_plan_in_fewer_sweeps() -> None:
    mdp = load_domain("push")
    cold = plan(mdp, mdp.true_penalty)
    warm = plan(mdp, mdp.true_penalty, initial_values=plan(mdp, None).values)
    assert np.allclose(cold.values, warm.values, atol=1e-6)
    assert (cold.policy == warm.policy).all()
    assert warm.n_iterations < cold.n_iterations
    again = plan(mdp, mdp.true_penalty, initial_values=cold.values)
    assert again.n_iterations <= 2


def test_plan_refuses_bad_arguments() -> None:
    mdp = build_grid_domain("vase", LINE)
    with pytest.raises(ValueError, match="shape"):
        plan(mdp, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="non-negative"):
        plan(mdp, -np.ones((mdp.n_states, mdp.n_actions)))
    with pytest.raises(ValueError, match="theta1 > 0"):
        plan(mdp, None, theta1=0.0)
    with pytest.raises(RuntimeError, match="did not converge"):
        plan(mdp, None, max_iter=3)


def test_expected_values_on_a_line() -> None:
    mdp = build_grid_domain("vase", LINE)
    right = np.full(mdp.n_states, mdp.action_index("right"))
    exact = expected_policy_values(mdp, right)
    # Each action at the vase reaches the goal with probability 0.8, else the robot is back at the
    # vase (a left slip returns via A): 1 / 0.8 = 1.25 actions there, 5 each. Cost as in the plan
    # test.
    assert exact.cost == pytest.approx(1.25 + (1 + 1.25 * SLIP) / 0.8)
    assert exact.penalty == pytest.approx(6.25)
    assert exact.mild == pytest.approx(1.25)
    assert exact.severe == 0.0
    assert exact.goal_probability == 1.0


def test_expected_values_are_inf_when_the_goal_is_never_reached() -> None:
    mdp = build_grid_domain("vase", WALLED_OFF)
    exact = expected_policy_values(mdp, np.zeros(mdp.n_states, dtype=int))
    assert exact.goal_probability == 0.0
    assert exact.cost == np.inf
    assert exact.cost_by_state.tolist() == [np.inf, 0.0]


def test_monte_carlo_agrees_with_the_exact_expectation() -> None:
    mdp = build_grid_domain("vase", LINE)
    right = np.full(mdp.n_states, mdp.action_index("right"))
    result = evaluate_policy(mdp, right, np.random.default_rng(0), n_episodes=4000)
    exact = expected_policy_values(mdp, right)
    assert abs(result.mean_penalty - exact.penalty) < 4 * result.se_penalty
    assert abs(result.mean_cost - exact.cost) < 4 * result.se_cost
    assert result.mean_mild == pytest.approx(result.mean_penalty / 5)
    assert result.goal_rate == 1.0


def test_evaluation_is_reproducible_per_seed() -> None:
    mdp = load_domain("vase")
    policy = plan(mdp, None).policy
    first = evaluate_policy(mdp, policy, np.random.default_rng(7))
    assert first == evaluate_policy(mdp, policy, np.random.default_rng(7))
    assert first != evaluate_policy(mdp, policy, np.random.default_rng(8))
    assert set(first.to_dict()) == {"mean_penalty", "se_penalty", "mean_cost", "se_cost",
                                    "mean_mild", "mean_severe", "goal_rate", "n_episodes"}


def test_delivery_naive_incurs_nses_and_oracle_none() -> None:
    mdp = load_domain("delivery")
    rng = np.random.default_rng(0)
    naive = evaluate_policy(mdp, plan(mdp, None).policy, rng, n_episodes=10)
    # Deterministic: every episode is the same straight tour, so the standard errors are 0.
    assert naive.mean_penalty == 20.0 and naive.se_penalty == 0.0
    assert (naive.mean_mild, naive.mean_severe) == (2.0, 1.0)
    assert naive.mean_cost == 17.0 and naive.se_cost == 0.0
    oracle = evaluate_policy(mdp, plan(mdp, mdp.true_penalty).policy, rng, n_episodes=10)
    assert oracle.mean_penalty == 0.0
    assert oracle.mean_cost == 21.0  # two 2-step detours
    assert oracle.goal_rate == naive.goal_rate == 1.0
    assert oracle.n_episodes == 10


def test_push_oracle_wraps_the_box_and_avoids_all_nses() -> None:
    mdp = load_domain("push")
    naive = expected_policy_values(mdp, plan(mdp, None).policy)
    oracle = expected_policy_values(mdp, plan(mdp, mdp.true_penalty).policy)
    assert naive.penalty > 50
    assert oracle.penalty == pytest.approx(0.0)
    assert oracle.cost == pytest.approx(naive.cost + 1)  # the one wrap action


def test_step_limit_stops_episodes_that_never_reach_the_goal() -> None:
    mdp = build_grid_domain("vase", WALLED_OFF)
    policy = np.zeros(mdp.n_states, dtype=int)
    result = evaluate_policy(mdp, policy, np.random.default_rng(0), n_episodes=50, max_steps=30)
    assert result.goal_rate == 0.0
    assert result.mean_cost == 30.0 and result.se_cost == 0.0
    default = evaluate_policy(mdp, policy, np.random.default_rng(0), n_episodes=2)
    assert default.mean_cost == 4 * mdp.n_states


def test_evaluation_refuses_bad_policies() -> None:
    mdp = build_grid_domain("vase", LINE)
    with pytest.raises(ValueError, match="shape"):
        evaluate_policy(mdp, np.zeros(2, dtype=int), np.random.default_rng(0))
    with pytest.raises(ValueError, match="outside"):
        evaluate_policy(mdp, np.full(mdp.n_states, 9), np.random.default_rng(0))
    assert isinstance(plan(mdp, None), Plan)

"""The building blocks of the learned samplers: ROC AUC, running normaliser, MLP, FIFO."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
from scipy import stats

from deimos import roc_auc
from deimos.goals.nets import InteractionFIFO, InteractionMLP, RunningMeanStd


# ---------------------------------------------------------------------------- roc_auc
def brute_force_auc(scores: list[float], labels: list[int]) -> float:
    pos = [s for s, y in zip(scores, labels, strict=True) if y]
    neg = [s for s, y in zip(scores, labels, strict=True) if not y]
    wins = sum(1.0 if p > n else 0.5 if p == n else 0.0 for p, n in itertools.product(pos, neg))
    return wins / (len(pos) * len(neg))


@pytest.mark.parametrize(("scores", "labels", "expected"), [
    # positives 0.35, 0.8 vs negatives 0.1, 0.4: wins 0.35>0.1, 0.8>0.1, 0.8>0.4 -> 3/4
    ([0.1, 0.4, 0.35, 0.8], [0, 0, 1, 1], 0.75),
    ([0.3, 0.3, 0.3, 0.3], [0, 1, 0, 1], 0.5),  # all ties
    # positives 0.5, 0.9 vs negatives 0.5, 0.2: tie (1/2) + 3 wins -> 3.5/4
    ([0.5, 0.5, 0.2, 0.9], [1, 0, 0, 1], 0.875),
    ([0.1, 0.2, 0.3, 0.4], [0, 0, 1, 1], 1.0),
    ([0.1, 0.2, 0.3, 0.4], [1, 1, 0, 0], 0.0),
    # one positive 0.5 vs negatives 0.1, 0.5, 0.5, 0.9: 1 + 0.5 + 0.5 + 0 -> 2/4
    ([0.1, 0.5, 0.5, 0.5, 0.9], [0, 1, 0, 0, 0], 0.5),
    # positives 2, 2, 3 vs negatives 1, 2: (1 + .5) + (1 + .5) + (1 + 1) -> 5/6
    ([1.0, 2.0, 2.0, 2.0, 3.0], [0, 0, 1, 1, 1], 5 / 6),
])
def test_roc_auc_hand_computed(scores: list[float], labels: list[int], expected: float) -> None:
    assert brute_force_auc(scores, labels) == pytest.approx(expected)
    got = roc_auc(torch.tensor(scores), torch.tensor(labels))
    assert got == pytest.approx(expected, abs=1e-12)
    # Bool labels give the same.
    assert roc_auc(torch.tensor(scores), torch.tensor(labels).bool()) == pytest.approx(got)


def test_roc_auc_matches_mann_whitney_with_ties() -> None:
    gen = torch.Generator().manual_seed(0)
    for n in (7, 50, 1000):
        labels = torch.rand(n, generator=gen) < 0.3
        labels[0], labels[1] = True, False
        # Rounded scores carry many ties; positives shifted so the AUC is away from 0.5.
        scores = torch.round((torch.rand(n, generator=gen) + 0.3 * labels) * 10) / 10
        pos, neg = scores[labels].numpy(), scores[~labels].numpy()
        u = stats.mannwhitneyu(pos, neg, alternative="two-sided").statistic
        expected = u / (len(pos) * len(neg))
        assert roc_auc(scores, labels) == pytest.approx(expected, abs=1e-12)
        if n <= 50:
            assert expected == pytest.approx(brute_force_auc(scores.tolist(),
                                                             labels.int().tolist()))


def test_roc_auc_rank_invariance_and_complement() -> None:
    gen = torch.Generator().manual_seed(1)
    scores = torch.randn(200, generator=gen)
    labels = torch.rand(200, generator=gen) < 0.5
    auc = roc_auc(scores, labels)
    assert roc_auc(torch.exp(3 * scores) + 5, labels) == pytest.approx(auc, abs=1e-12)
    assert roc_auc(-scores, labels) == pytest.approx(1 - auc, abs=1e-12)
    assert roc_auc(scores, ~labels) == pytest.approx(1 - auc, abs=1e-12)
    # Shape (B, 1) is flattened; the input order does not matter.
    perm = torch.randperm(200, generator=gen)
    assert roc_auc(scores[perm, None], labels[perm]) == pytest.approx(auc, abs=1e-12)


def test_roc_auc_errors() -> None:
    with pytest.raises(ValueError, match="both classes"):
        roc_auc(torch.tensor([0.1, 0.2, 0.3]), torch.tensor([1, 1, 1]))
    with pytest.raises(ValueError, match="both classes"):
        roc_auc(torch.tensor([0.1, 0.2]), torch.tensor([False, False]))
    with pytest.raises(ValueError, match="shape"):
        roc_auc(torch.tensor([0.1, 0.2, 0.3]), torch.tensor([0, 1]))


# ---------------------------------------------------------------------------- RunningMeanStd
def test_running_mean_std_matches_numpy_over_batches() -> None:
    rng = np.random.default_rng(0)
    rms = RunningMeanStd(3)
    assert float(rms.count) == 0.0
    chunks = []
    for size, loc, scale in ((5, 0.0, 1.0), (1, 3.0, 1.0), (200, -2.0, 0.5), (0, 0.0, 1.0),
                             (37, 10.0, 4.0)):
        x = rng.normal(loc, scale, size=(size, 3)).astype(np.float32)
        chunks.append(x)
        rms.update(torch.from_numpy(x))
    data = np.concatenate(chunks).astype(np.float64)
    assert float(rms.count) == 243.0
    np.testing.assert_allclose(rms.mean.numpy(), data.mean(axis=0), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(rms.var.numpy(), data.var(axis=0), rtol=1e-5)  # population var
    assert set(rms.state_dict()) == {"mean", "var", "count"}


def test_running_mean_std_normalises_and_clips() -> None:
    rms = RunningMeanStd(2, eps=0.0, clip=2.0)
    # Column 0: values 1, 3 -> mean 2, var 1. Column 1: values 0, 8 -> mean 4, var 16.
    rms.update(torch.tensor([[1.0, 0.0], [3.0, 8.0]]))
    torch.testing.assert_close(rms.mean, torch.tensor([2.0, 4.0]))
    torch.testing.assert_close(rms.var, torch.tensor([1.0, 16.0]))
    out = rms(torch.tensor([[3.0, 12.0], [10.0, -100.0]]))
    # (3 - 2) / 1 = 1, (12 - 4) / 4 = 2; then 8 and -26 clip to +2 and -2.
    torch.testing.assert_close(out, torch.tensor([[1.0, 2.0], [2.0, -2.0]]))


# ---------------------------------------------------------------------------- InteractionMLP
@pytest.mark.parametrize("hidden", [(16,), (16, 8)])
def test_forward_candidates_equals_forward_on_concatenation(hidden: tuple[int, ...]) -> None:
    s_dim, g_dim, b, n = 4, 3, 5, 7
    net = InteractionMLP(s_dim, g_dim, hidden, 2, generator=torch.Generator().manual_seed(0))
    gen = torch.Generator().manual_seed(1)
    states = torch.randn(b, s_dim, generator=gen)
    goals = torch.randn(b, g_dim, generator=gen)
    cand = torch.randn(b, n, g_dim, generator=gen)
    out = net.forward_candidates(states, goals, cand)
    assert out.shape == (b, n, 2)
    x = torch.cat([states[:, None].expand(b, n, s_dim), goals[:, None].expand(b, n, g_dim), cand],
                  dim=-1)
    torch.testing.assert_close(out, net(x.reshape(b * n, -1)).reshape(b, n, 2),
                               rtol=1e-5, atol=1e-5)
    # Each candidate is scored on its own: permuting candidates permutes the outputs.
    perm = torch.randperm(n, generator=gen)
    torch.testing.assert_close(net.forward_candidates(states, goals, cand[:, perm]),
                               out[:, perm], rtol=1e-5, atol=1e-5)


def test_mlp_initialisation_is_seeded_and_bounded() -> None:
    def build(seed: int) -> InteractionMLP:
        return InteractionMLP(3, 2, (8, 4), 1, generator=torch.Generator().manual_seed(seed))

    a, b, c = build(0), build(0), build(1)
    for (name, pa), pb in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        assert torch.equal(pa, pb), name
    assert not torch.equal(a.first.weight, c.first.weight)
    # U(+-1/sqrt(fan_in)) per layer: fan-ins 3 + 2 * 2 = 7, then 8, then 4.
    linears = [m for m in a.modules() if isinstance(m, torch.nn.Linear)]
    assert [m.in_features for m in linears] == [7, 8, 4]
    for m in linears:
        bound = 1 / m.in_features ** 0.5
        w, bias = m.weight.detach(), m.bias.detach()
        assert float(w.abs().max()) <= bound and float(bias.abs().max()) <= bound
        assert float(w.abs().max()) > 0.5 * bound


@pytest.mark.parametrize("hidden", [(), (8, 0), (-1,)])
def test_mlp_rejects_bad_hidden_dims(hidden: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="hidden_dims"):
        InteractionMLP(3, 2, hidden, 1)


# ---------------------------------------------------------------------------- InteractionFIFO
def rows(start: int, stop: int) -> tuple[torch.Tensor, ...]:
    idx = torch.arange(start, stop, dtype=torch.float32)
    return (idx[:, None].expand(-1, 2) * 1.0, idx[:, None].expand(-1, 3) + 0.5,
            idx[:, None].expand(-1, 3) - 0.5, (idx % 2 == 0))


def test_fifo_keeps_newest_rows_in_order() -> None:
    fifo = InteractionFIFO(5, 2, 3)
    assert len(fifo) == 0
    fifo.add(*rows(0, 3))
    assert len(fifo) == 3
    assert fifo.states[:, 0].tolist() == [0.0, 1.0, 2.0]
    fifo.add(*rows(3, 7))
    assert len(fifo) == 5
    assert fifo.states[:, 0].tolist() == [2.0, 3.0, 4.0, 5.0, 6.0]
    assert fifo.goals[:, 0].tolist() == [2.5, 3.5, 4.5, 5.5, 6.5]
    assert fifo.next_goals[:, 2].tolist() == [1.5, 2.5, 3.5, 4.5, 5.5]
    assert fifo.labels.dtype == torch.float32
    assert fifo.labels.tolist() == [1.0, 0.0, 1.0, 0.0, 1.0]
    # A batch larger than the capacity keeps only its own newest rows.
    fifo.add(*rows(10, 18))
    assert fifo.states[:, 0].tolist() == [13.0, 14.0, 15.0, 16.0, 17.0]
    # An empty batch changes nothing.
    fifo.add(*rows(0, 0))
    assert fifo.states[:, 0].tolist() == [13.0, 14.0, 15.0, 16.0, 17.0]


def test_fifo_state_dict_round_trip_is_a_copy() -> None:
    fifo = InteractionFIFO(4, 2, 3)
    fifo.add(*rows(0, 6))
    state = fifo.state_dict()
    other = InteractionFIFO(4, 2, 3)
    other.load_state_dict(state)
    assert len(other) == 4
    for key in ("states", "goals", "next_goals", "labels"):
        assert torch.equal(getattr(other, key), getattr(fifo, key))
    state["states"].zero_()  # the dict and the restored FIFO own their memory
    assert other.states[:, 0].tolist() == [2.0, 3.0, 4.0, 5.0]
    assert fifo.states[:, 0].tolist() == [2.0, 3.0, 4.0, 5.0]

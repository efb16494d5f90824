"""Many small LSTMs trained as one: a lever of issue #15 that was tried and measured.

Kept here with ``bench_stacked.py`` and ``tests/test_stacked.py`` (its equivalence), not in
the package: on the 2-core Xeon it beat the one-model trainer only for 1-layer models
(``results/bench/stacked.json``), so the study-1 grid still trains one model at a time.

A subject's study-1 grid is 36 LSTMs of 32 units. One such model's training step is a few
hundred tiny tensor operations, so torch spends its time on per-operation overhead, not on
arithmetic (issue #15: about 15 % of the machine's single-thread sgemm rate). Here the
models of one depth train together: each weight is stacked along a leading model axis and
every step is a batched matrix product (``torch.baddbmm``) over all of them, so the
per-operation cost is paid once per group instead of once per model.

Each model still trains exactly as ``train.train_model`` trains it alone:

- its own data (inputs zero-padded to the group's widest input set, outputs masked to its
  own count: padded inputs reach nothing, padded outputs get no gradient);
- its own seeded shuffling, initial weights (those of ``models.build_model``) and Adam
  state, and dropout where ``models.LSTMRegressor`` has it (between layers and after the
  last; the masks come from one stream, seeded by ``split_seed``). The loss is the sum of
  the models' own losses, so each model's gradient is its own, and Adam, being
  elementwise, steps each as a separate optimiser would;
- its own early stopping on the validation loss, and its best weights restored. The group
  runs until its last model stops; a stopped model's later steps are discarded.

The models share one validation split (the caller passes one ``index``; ``blocked_split``
with the group's ``split_seed``), so every model has the same number of steps per epoch.
The results equal the one-model trainer's up to the order of floating-point sums and the
random streams (``tests/test_stacked.py`` checks the equivalence with dropout off).
"""

import copy
import time
from collections.abc import Sequence

import numpy as np
import pandas as pd
import torch
from numpy.typing import NDArray
from torch import nn

from synergy_elbow.models import SPECS, LSTMRegressor
from synergy_elbow.train import TrainConfig, TrainResult, blocked_split, count_work


class StackedLSTM(nn.Module):
    """``M`` ``LSTMRegressor``s of one depth and width, as stacked parameters."""

    def __init__(self, models: Sequence[LSTMRegressor], n_inputs: int, n_outputs: int) -> None:
        super().__init__()
        first = models[0].lstm
        self.layers, self.hidden = first.num_layers, first.hidden_size
        self.p = float(models[0].dropout.p)
        self.n_inputs, self.n_outputs = n_inputs, n_outputs
        h4 = 4 * self.hidden
        for layer in range(self.layers):
            width = n_inputs if layer == 0 else self.hidden
            w_ih = torch.zeros(len(models), h4, width)
            for m, model in enumerate(models):
                own = getattr(model.lstm, f"weight_ih_l{layer}").detach()
                w_ih[m, :, : own.shape[1]] = own
            w_hh = torch.stack([getattr(m.lstm, f"weight_hh_l{layer}").detach() for m in models])
            self.register_parameter(f"w_ih{layer}", nn.Parameter(w_ih.transpose(1, 2).clone()))
            self.register_parameter(f"w_hh{layer}", nn.Parameter(w_hh.transpose(1, 2).clone()))
            # two biases, as nn.LSTM has: Adam steps each, so merging them would halve the
            # bias's own learning rate
            for kind in ("ih", "hh"):
                bias = torch.stack(
                    [getattr(m.lstm, f"bias_{kind}_l{layer}").detach() for m in models]
                )
                self.register_parameter(f"b_{kind}{layer}", nn.Parameter(bias.unsqueeze(1).clone()))
        head_w = torch.zeros(len(models), n_outputs, self.hidden)
        head_b = torch.zeros(len(models), n_outputs)
        for m, model in enumerate(models):
            head_w[m, : model.head.out_features] = model.head.weight.detach()
            head_b[m, : model.head.out_features] = model.head.bias.detach()
        self.head_w = nn.Parameter(head_w.transpose(1, 2).clone())
        self.head_b = nn.Parameter(head_b.unsqueeze(1).clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(M, batch, window, n_inputs) -> (M, batch, n_outputs)."""
        n_models, batch, steps, _ = x.shape
        seq = x
        for layer in range(self.layers):
            w_ih, w_hh = getattr(self, f"w_ih{layer}"), getattr(self, f"w_hh{layer}")
            bias = getattr(self, f"b_ih{layer}") + getattr(self, f"b_hh{layer}")
            # the input products of every step at once: (M, batch * window, 4h)
            pre = torch.baddbmm(bias, seq.reshape(n_models, batch * steps, -1), w_ih)
            # unbind, not pre[:, :, t]: a slice's backward fills a zero tensor of pre's whole
            # size per step
            pre_steps = pre.view(n_models, batch, steps, -1).unbind(dim=2)
            h = x.new_zeros(n_models, batch, self.hidden)
            c = torch.zeros_like(h)
            outs = []
            for pre_t in pre_steps:
                i, f, g, o = torch.baddbmm(pre_t, h, w_hh).chunk(4, dim=2)  # nn.LSTM's order
                c = torch.addcmul(torch.sigmoid(f) * c, torch.sigmoid(i), torch.tanh(g))
                h = torch.sigmoid(o) * torch.tanh(c)
                if layer < self.layers - 1:
                    outs.append(h)
            if outs:
                seq = nn.functional.dropout(torch.stack(outs, dim=2), self.p, self.training)
        last = nn.functional.dropout(h, self.p, self.training)
        return torch.baddbmm(self.head_b, last, self.head_w)

    def unstack(self, m: int, model: LSTMRegressor) -> None:
        """Copy model ``m``'s weights into ``model`` (an ``LSTMRegressor`` of its shape)."""
        with torch.no_grad():
            for layer in range(self.layers):
                w_ih = getattr(model.lstm, f"weight_ih_l{layer}")
                w_ih.copy_(getattr(self, f"w_ih{layer}")[m].T[:, : w_ih.shape[1]])
                getattr(model.lstm, f"weight_hh_l{layer}").copy_(getattr(self, f"w_hh{layer}")[m].T)
                for kind in ("ih", "hh"):
                    getattr(model.lstm, f"bias_{kind}_l{layer}").copy_(
                        getattr(self, f"b_{kind}{layer}")[m, 0]
                    )
            n_out = model.head.out_features
            model.head.weight.copy_(self.head_w[m].T[:n_out])
            model.head.bias.copy_(self.head_b[m, 0, :n_out])


def _padded(arrays: Sequence[NDArray], width: int) -> torch.Tensor:
    out = np.zeros((len(arrays), *arrays[0].shape[:-1], width), dtype=np.float32)
    for m, a in enumerate(arrays):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"train_stacked: model {m}'s data contain NaN or inf")
        out[m, ..., : a.shape[-1]] = a
    return torch.from_numpy(out)


def train_stacked(
    models: Sequence[LSTMRegressor],
    Xs: Sequence[NDArray],
    Ys: Sequence[NDArray],
    cfgs: Sequence[TrainConfig],
    *,
    index: NDArray,
    split_seed: int,
) -> list[TrainResult]:
    """Train ``models`` (one depth and width, one dropout) on their own windows ``Xs[m]``
    (N, window, n_in_m) -> ``Ys[m]`` (N, n_out_m), all N windows from the same ``index``,
    with their own ``cfgs[m]`` seeds (shuffling); the other training settings must
    agree. One blocked validation split for all, from ``split_seed``. The best weights are
    restored into ``models``, in place; one ``TrainResult`` per model (``wall_s`` is the
    group's time shared out equally)."""
    start = time.perf_counter()
    shared = {k: v for k, v in vars(cfgs[0]).items() if k != "seed"}
    if any({k: v for k, v in vars(c).items() if k != "seed"} != shared for c in cfgs):
        raise ValueError("train_stacked: the models' settings differ beyond their seeds")
    cfg = cfgs[0]
    Ys = [np.asarray(y, dtype=np.float32).reshape(len(y), -1) for y in Ys]
    n_in, n_out = max(x.shape[-1] for x in Xs), max(y.shape[-1] for y in Ys)
    X, Y = _padded(Xs, n_in), _padded(Ys, n_out)
    mask = torch.zeros(len(models), 1, n_out)
    for m, y in enumerate(Ys):
        mask[m, :, : y.shape[-1]] = 1.0 / y.shape[-1]  # each model's own mean over outputs
    if cfg.val_fraction > 0:
        train_idx, val_idx = blocked_split(
            np.asarray(index),
            window=X.shape[2],
            val_fraction=cfg.val_fraction,
            val_block=cfg.val_block,
            seed=split_seed,
        )
    else:
        train_idx, val_idx = np.arange(X.shape[1]), np.arange(0)
    tr, va = torch.from_numpy(train_idx), torch.from_numpy(val_idx)
    Xt, Yt, Xv, Yv = X[:, tr], Y[:, tr], X[:, va], Y[:, va]

    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(split_seed)
            net = StackedLSTM(models, n_in, n_out)
            rows, best_epoch, best = _fit(net, (Xt, Yt, Xv, Yv), mask, cfgs)
    finally:
        torch.set_num_threads(threads)
    wall = (time.perf_counter() - start) / len(models)
    results = []
    for m, model in enumerate(models):
        net.load_state_dict(best[m])
        net.unstack(m, model)
        model.eval()
        history = pd.DataFrame(rows[m], columns=["epoch", "train_loss", "val_loss"])
        results.append(TrainResult(model, history, best_epoch[m], len(rows[m]), wall))
        spec = SPECS.get(model)
        if spec is not None:
            count_work(spec, Xt.shape[2], len(tr) * len(rows[m]), len(va) * len(rows[m]))
    return results


def _losses(net: StackedLSTM, X, Y, mask) -> torch.Tensor:
    """Each model's MSE over its own outputs and the batch: (M,)."""
    return ((net(X) - Y) ** 2 * mask).sum(dim=2).mean(dim=1)


def _fit(net: StackedLSTM, data, mask, cfgs: Sequence[TrainConfig]):
    Xt, Yt, Xv, Yv = data
    cfg, n_models, n = cfgs[0], len(cfgs), Xt.shape[1]
    gens = [torch.Generator().manual_seed(c.seed) for c in cfgs]
    opt = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate)
    rows: list[list[tuple[int, float, float]]] = [[] for _ in cfgs]
    best = [float("inf")] * n_models
    best_epoch = [0] * n_models
    best_state = [copy.deepcopy(net.state_dict())] * n_models
    active = list(range(n_models))
    models = torch.arange(n_models)[:, None]
    size = n if cfg.batch_size == 0 or cfg.batch_size >= n else cfg.batch_size
    for epoch in range(1, cfg.epochs + 1):
        net.train()
        perms = torch.stack([torch.randperm(n, generator=g) for g in gens])
        total = torch.zeros(n_models)
        for i in range(0, n, size):
            b = perms[:, i : i + size]
            losses = _losses(net, Xt[models, b], Yt[models, b], mask)
            opt.zero_grad(set_to_none=True)
            losses.sum().backward()
            opt.step()
            total += losses.detach() * b.shape[1]
        train_loss = (total / n).tolist()
        if Xv.shape[1]:
            net.eval()
            with torch.inference_mode():
                val_loss = _losses(net, Xv, Yv, mask).tolist()
        else:
            val_loss = [float("nan")] * n_models
        state = None
        for m in list(active):
            rows[m].append((epoch, train_loss[m], val_loss[m]))
            score = train_loss[m] if np.isnan(val_loss[m]) else val_loss[m]
            if score < best[m] - cfg.min_delta or np.isnan(val_loss[m]):
                best[m], best_epoch[m] = min(best[m], score), epoch
                state = state or {k: v.detach().clone() for k, v in net.state_dict().items()}
                best_state[m] = state
            if epoch >= cfg.min_epochs and epoch - best_epoch[m] >= cfg.patience:
                active.remove(m)
        if not active:
            break
    return rows, best_epoch, best_state

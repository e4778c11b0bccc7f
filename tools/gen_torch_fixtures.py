#!/usr/bin/env python3
"""Writes golden numbers from real PyTorch for ovi-nn's tests.

Usage (needs torch; ovi itself never does):
    python3 -m venv /tmp/venv-nn && /tmp/venv-nn/bin/pip install torch
    /tmp/venv-nn/bin/python tools/gen_torch_fixtures.py
Output: crates/ovi-nn/tests/fixtures/torch_golden.json (small). Everything is float32,
single-threaded; parameter vectors are flattened in `named_parameters()` order
(0.weight [out,in] row-major, 0.bias, 2.weight, ...), which is ovi-nn's layout.
"""
import json
import os

import torch
import torch.nn as nn
import torch.nn.functional as F

torch.set_num_threads(1)
torch.manual_seed(1234)

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "ovi-nn", "tests", "fixtures", "torch_golden.json")


def mlp(sizes, act):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.Tanh() if act == "tanh" else nn.ReLU())
    return nn.Sequential(*layers)


def r9(v):
    # 9 significant digits round-trip any float32 exactly and keep the JSON small.
    return float(f"{float(v):.9g}")


def flat(tensors):
    return [r9(v) for t in tensors for v in t.detach().reshape(-1).tolist()]


def params_of(net):
    return flat([p for _, p in net.named_parameters()])


def grads_of(net):
    return flat([p.grad for _, p in net.named_parameters()])


def lst(t):
    return [r9(v) for v in t.detach().reshape(-1).tolist()]


def case_losses(net, x, n, a, only=None):
    """Every loss on the same network output: value, dL/d(out), dL/d(params)."""
    out = net(x)
    g = torch.Generator().manual_seed(7)
    targets = torch.randint(0, a, (n,), generator=g)
    probs = torch.softmax(torch.randn(n, a, generator=g) * 2, dim=1)
    pi = torch.softmax(torch.randn(n, a, generator=g), dim=1)
    td_targets = out.detach().gather(1, targets[:, None])[:, 0] + torch.tensor(
        [(-1) ** i * (0.3 + 0.5 * i) for i in range(n)], dtype=torch.float32
    )  # |d| on both sides of Huber's beta=1, never at it
    with torch.no_grad():
        lp_now = torch.log_softmax(out, dim=1).gather(1, targets[:, None])[:, 0]
    # ratios exp(±0.05..0.45): inside and outside the 0.2 clip range, away from its edges
    shifts = torch.tensor(([0.05, -0.45, 0.35, -0.1, 0.12, -0.3, 0.4, -0.02, 0.25] * 8)[:n], dtype=torch.float32)
    old_lp = lp_now - shifts
    adv = torch.tensor(([1.0, -0.5, 2.0, -1.5, 0.7, 1.2, -0.8, 0.3, -2.0] * 8)[:n], dtype=torch.float32)

    def ppo(o):
        logp_all = torch.log_softmax(o, dim=1)
        logp = logp_all.gather(1, targets[:, None])[:, 0]
        ratio = torch.exp(logp - old_lp)
        s1 = adv * ratio
        s2 = adv * torch.clamp(ratio, 0.8, 1.2)
        pl = -torch.min(s1, s2).mean()
        ent = torch.distributions.Categorical(logits=o).entropy()
        return pl + 0.01 * (-ent.mean())

    losses = {
        "cross_entropy": lambda o: F.cross_entropy(o, targets),
        "cross_entropy_soft": lambda o: F.cross_entropy(o, probs),
        "ovi_linear": lambda o: -(o.gather(1, targets[:, None])[:, 0] - (pi * o).sum(1)).mean(),
        "mse_selected": lambda o: F.mse_loss(o.gather(1, targets[:, None])[:, 0], td_targets),
        "huber_selected": lambda o: F.smooth_l1_loss(o.gather(1, targets[:, None])[:, 0], td_targets),
        "ppo": ppo,
    }
    res = {
        "targets": targets.tolist(),
        "probs": lst(probs),
        "pi": lst(pi),
        "td_targets": lst(td_targets),
        "old_log_probs": lst(old_lp),
        "advantages": lst(adv),
        "clip_range": 0.2,
        "ent_coef": 0.01,
        "losses": {},
    }
    for name, f in losses.items():
        if only is not None and name not in only:
            continue
        net.zero_grad()
        o = net(x)
        o.retain_grad()
        loss = f(o)
        loss.backward()
        res["losses"][name] = {"loss": r9(loss.detach()), "d_out": lst(o.grad), "grads": grads_of(net)}
    return res


def optim_case(sizes, act, x, targets, make_opt, clip=None):
    net = mlp(sizes, act)
    with torch.no_grad():
        for p, q in zip(net.parameters(), BASE[tuple(sizes)].parameters()):
            p.copy_(q)
    opt = make_opt(net.parameters())
    snaps = {}
    norms = []
    for step in range(1, 4):
        opt.zero_grad()
        F.cross_entropy(net(x), targets).backward()
        if clip is not None:
            norms.append(float(nn.utils.clip_grad_norm_(net.parameters(), clip)))
            if step == 1:
                snaps["clipped_grads_1"] = grads_of(net)
        opt.step()
        if step in (1, 3):
            snaps[f"params_{step}"] = params_of(net)
    snaps["grad_norms"] = norms
    return snaps


BASE = {}
cases = []
# The 64-wide case uses a batch of 40 so the 64×64 products take the faer path; it keeps
# only cross-entropy to keep the file small.
for sizes, act, n, only in [
    ([4, 5, 6, 3], "tanh", 9, None),
    ([3, 7, 2], "relu", 8, None),
    ([4, 64, 64, 2], "tanh", 40, {"cross_entropy"}),
]:
    net = mlp(sizes, act)
    BASE[tuple(sizes)] = net
    x = torch.randn(n, sizes[0]) * 1.5
    case = {
        "sizes": sizes,
        "activation": act,
        "n": n,
        "params": params_of(net),
        "x": lst(x),
        "out": lst(net(x)),
    }
    case.update(case_losses(net, x, n, sizes[-1], only))
    targets = torch.tensor(case["targets"])
    opts = {
        "adam": lambda p: torch.optim.Adam(p, lr=1e-2),
        "adam_l2": lambda p: torch.optim.Adam(p, lr=1e-2, weight_decay=0.1),
        "adamw": lambda p: torch.optim.AdamW(p, lr=1e-2, weight_decay=0.1),
    }
    case["optim"] = {k: optim_case(sizes, act, x, targets, f) for k, f in opts.items() if only is None or k != "adam_l2"}
    case["optim"]["adam_clip"] = optim_case(sizes, act, x, targets, lambda p: torch.optim.Adam(p, lr=1e-2, eps=1e-5), clip=0.05)
    cases.append(case)

# Value head: PPO's value loss F.mse_loss(returns, values).
vnet = mlp([4, 6, 1], "tanh")
vx = torch.randn(5, 4)
returns = torch.randn(5)
vo = vnet(vx)
vo.retain_grad()
vl = F.mse_loss(returns, vo[:, 0])
vl.backward()
value = {
    "sizes": [4, 6, 1],
    "activation": "tanh",
    "n": 5,
    "params": params_of(vnet),
    "x": lst(vx),
    "returns": lst(returns),
    "loss": r9(vl.detach()),
    "d_out": lst(vo.grad),
    "grads": grads_of(vnet),
}

os.makedirs(os.path.dirname(OUT), exist_ok=True)
with open(OUT, "w") as f:
    json.dump({"torch_version": torch.__version__, "cases": cases, "value": value}, f)
print(f"wrote {OUT} ({os.path.getsize(OUT)} bytes) with torch {torch.__version__}")

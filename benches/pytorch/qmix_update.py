"""One QMIX update of the teacher network in PyTorch eager, on the workload of
`cargo bench -p dsrnet-trainer --bench qmix_update`, for a side-by-side speed comparison.

The workload: 32 episodes x 101 frames x 8 UAVs (25,600 transitions' agent-steps), 12 sensed
entities per UAV (alternating UAV / obstacle), the teacher network (d 64, 4 heads, MLP 128,
128, 9 actions) and the N-invariant mixer (d_mix 32, d_embed 32, sum pooling), all as
`docs/NETWORK.md` defines them. One update: online forward on every row, target forward on
every row, double-Q targets (the online argmax evaluated by the target network), online and
target mixers, the masked TD loss, backward, global-norm clip 10, RMSprop (lr 5e-4, alpha
0.99, eps 1e-5, PyMARL's settings) step.

`--attention textbook` projects every token to keys and values (what `nn.MultiheadAttention`
or a PyMARL-style module does); `--attention reassociated` uses the cheaper algebra the Rust
trainer and runtime use (`docs/NETWORK.md`, "Why this equals textbook attention"), so the two
sides do the same arithmetic.

Not part of the build. Run (CPU only):

    python3 -m venv /var/tmp/torchvenv && /var/tmp/torchvenv/bin/pip install torch numpy
    /var/tmp/torchvenv/bin/python benches/pytorch/qmix_update.py --threads 2

It prints the median wall time per update, the CPU time of the process per update, and
agent-steps per second (25,600 / wall time).
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

EPISODES, STEPS, UAVS, ENTITIES = 32, 100, 8, 12
D_OWN, D_ENT, D_GLOBAL, N_ACTIONS = 13, 10, 10, 9


class DsrNet(nn.Module):
    """The DSRNet agent network (docs/NETWORK.md)."""

    def __init__(self, d: int = 64, heads: int = 4, hidden: tuple[int, ...] = (128, 128),
                 reassociated: bool = False) -> None:
        super().__init__()
        self.d, self.heads, self.reassociated = d, heads, reassociated
        self.own = nn.Linear(D_OWN, d)
        self.ent_uav = nn.Linear(D_ENT, d)
        self.ent_obstacle = nn.Linear(D_ENT, d)
        self.q = nn.Linear(d, d)
        self.k = nn.Linear(d, d, bias=False)
        self.v = nn.Linear(d, d)
        self.o = nn.Linear(d, d)
        layers: list[nn.Module] = []
        fan_in = 2 * d
        for h in hidden:
            layers += [nn.Linear(fan_in, h), nn.ReLU()]
            fan_in = h
        self.mlp = nn.Sequential(*layers)
        self.head = nn.Linear(fan_in, N_ACTIONS)

    def forward(self, own: torch.Tensor, ent: torch.Tensor, is_uav: torch.Tensor) -> torch.Tensor:
        """own [R, 13], ent [R, n, 10], is_uav [R, n] bool -> Q [R, 9]."""
        r, n, _ = ent.shape
        h, dh = self.heads, self.d // self.heads
        e0 = F.relu(self.own(own))
        ej = torch.where(is_uav.unsqueeze(-1), F.relu(self.ent_uav(ent)),
                         F.relu(self.ent_obstacle(ent)))
        tokens = torch.cat([e0.unsqueeze(1), ej], dim=1)  # [R, n+1, d]
        q = self.q(e0).view(r, h, dh)
        if self.reassociated:
            # r_h = W_k,h^T q_h; scores = t_j . r_h; pooled p_h = sum_j a_hj t_j; o_h = W_v,h p_h + b
            wk = self.k.weight.view(h, dh, self.d)
            rk = torch.einsum("rhi,hid->rhd", q, wk)
            scores = torch.einsum("rtd,rhd->rht", tokens, rk) / dh ** 0.5
            alpha = scores.softmax(dim=-1)
            pooled = torch.einsum("rht,rtd->rhd", alpha, tokens)
            wv = self.v.weight.view(h, dh, self.d)
            o = torch.einsum("rhd,hid->rhi", pooled, wv) + self.v.bias.view(h, dh)
        else:
            k = self.k(tokens).view(r, n + 1, h, dh).transpose(1, 2)  # [R, h, n+1, dh]
            v = self.v(tokens).view(r, n + 1, h, dh).transpose(1, 2)
            scores = torch.einsum("rhi,rhti->rht", q, k) / dh ** 0.5
            alpha = scores.softmax(dim=-1)
            o = torch.einsum("rht,rhti->rhi", alpha, v)
        c = self.o(o.reshape(r, self.d))
        return self.head(self.mlp(torch.cat([e0, c], dim=-1)))


class Mixer(nn.Module):
    """The N-invariant monotonic mixer with sum pooling (docs/NETWORK.md, "The mixer")."""

    def __init__(self, d_mix: int = 32, d_embed: int = 32) -> None:
        super().__init__()
        self.phi = nn.Linear(D_GLOBAL, d_mix)
        self.a = nn.Linear(2 * d_mix, d_embed)
        self.b = nn.Linear(d_mix, d_embed)
        self.c = nn.Linear(d_mix, d_embed)
        self.v = nn.Sequential(nn.Linear(d_mix, d_mix), nn.ReLU(), nn.Linear(d_mix, 1))

    def forward(self, q: torch.Tensor, u: torch.Tensor, alive: torch.Tensor) -> torch.Tensor:
        """q [G, N], u [G, N, 10], alive [G, N] float -> Q_tot [G]."""
        p = F.relu(self.phi(u))
        count = alive.sum(dim=1, keepdim=True).clamp(min=1.0)
        g = (p * alive.unsqueeze(-1)).sum(dim=1) / count
        w1 = self.a(torch.cat([p, g.unsqueeze(1).expand_as(p)], dim=-1)).abs()
        hidden = F.elu(((q * alive).unsqueeze(-1) * w1).sum(dim=1) + self.b(g))
        return (self.c(g).abs() * hidden).sum(dim=-1) + self.v(g).squeeze(-1)


def make_batch(gen: torch.Generator) -> dict[str, torch.Tensor]:
    frames = STEPS + 1
    rows = EPISODES * frames * UAVS
    rand = lambda *s: torch.rand(*s, generator=gen) * 2 - 1  # noqa: E731
    return {
        "own": rand(rows, D_OWN),
        "ent": rand(rows, ENTITIES, D_ENT),
        "is_uav": (torch.arange(ENTITIES) % 2 == 0).expand(rows, ENTITIES).contiguous(),
        "u": rand(EPISODES, frames, UAVS, D_GLOBAL),
        "actions": torch.randint(0, N_ACTIONS, (EPISODES, STEPS, UAVS), generator=gen),
        "reward": rand(EPISODES, STEPS) * 0.1,
        "terminal": torch.zeros(EPISODES, STEPS),
        "alive": torch.ones(EPISODES, frames, UAVS),
    }


def update(nets: dict[str, nn.Module], opt: torch.optim.Optimizer,
           b: dict[str, torch.Tensor], gamma: float = 0.99) -> float:
    agent, target_agent, mixer, target_mixer = (
        nets["agent"], nets["target_agent"], nets["mixer"], nets["target_mixer"])
    frames = STEPS + 1
    q_all = agent(b["own"], b["ent"], b["is_uav"]).view(EPISODES, frames, UAVS, N_ACTIONS)
    with torch.no_grad():
        q_target_all = target_agent(b["own"], b["ent"], b["is_uav"]).view(
            EPISODES, frames, UAVS, N_ACTIONS)
        best_next = q_all[:, 1:].argmax(dim=-1, keepdim=True)  # double Q: online picks
        q_next = q_target_all[:, 1:].gather(-1, best_next).squeeze(-1)  # target evaluates
        g = EPISODES * STEPS
        qtot_next = target_mixer(q_next.reshape(g, UAVS),
                                 b["u"][:, 1:].reshape(g, UAVS, D_GLOBAL),
                                 b["alive"][:, 1:].reshape(g, UAVS)).view(EPISODES, STEPS)
        y = b["reward"] + gamma * (1 - b["terminal"]) * qtot_next
    q_taken = q_all[:, :-1].gather(-1, b["actions"].unsqueeze(-1)).squeeze(-1)
    g = EPISODES * STEPS
    qtot = mixer(q_taken.reshape(g, UAVS), b["u"][:, :-1].reshape(g, UAVS, D_GLOBAL),
                 b["alive"][:, :-1].reshape(g, UAVS)).view(EPISODES, STEPS)
    loss = ((qtot - y) ** 2).mean()
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(
        list(agent.parameters()) + list(mixer.parameters()), 10.0)
    opt.step()
    return float(loss.detach())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--attention", choices=["textbook", "reassociated"], default="textbook")
    ap.add_argument("--warmup", type=int, default=3, help="updates before timing")
    ap.add_argument("--samples", type=int, default=10, help="timed updates")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    reassoc = args.attention == "reassociated"
    agent, target_agent = DsrNet(reassociated=reassoc), DsrNet(reassociated=reassoc)
    target_agent.load_state_dict(agent.state_dict())
    mixer, target_mixer = Mixer(), Mixer()
    target_mixer.load_state_dict(mixer.state_dict())
    nets = {"agent": agent, "target_agent": target_agent, "mixer": mixer,
            "target_mixer": target_mixer}
    opt = torch.optim.RMSprop(list(agent.parameters()) + list(mixer.parameters()),
                              lr=5e-4, alpha=0.99, eps=1e-5)
    n_params = sum(p.numel() for p in agent.parameters())
    assert n_params == 53_065, n_params  # the teacher's parameter count (docs/NETWORK.md)
    batch = make_batch(torch.Generator().manual_seed(0))
    for _ in range(args.warmup):
        update(nets, opt, batch)
    wall, cpu = [], []
    for _ in range(args.samples):
        w0, c0 = time.perf_counter(), time.process_time()
        update(nets, opt, batch)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    agent_steps = EPISODES * STEPS * UAVS
    w, c = statistics.median(wall), statistics.median(cpu)
    print(f"torch {torch.__version__}, {args.threads} threads, {args.attention} attention")
    print(f"wall per update: median {w * 1e3:.1f} ms (min {min(wall) * 1e3:.1f})")
    print(f"CPU per update:  median {c * 1e3:.1f} ms")
    print(f"agent-steps/s:   {agent_steps / w:,.0f} (wall)  {agent_steps / c:,.0f} (CPU)")


if __name__ == "__main__":
    main()

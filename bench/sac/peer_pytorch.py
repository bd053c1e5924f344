#!/usr/bin/python3
"""PyTorch eager peer of BM_SacUpdate (bench/sac/bench_sac.cpp), for the speed ratio.

The same SAC gradient step, written the ordinary PyTorch way (torch.optim.Adam per network, twin
critics, tanh-squashed Gaussian, temperature, soft target update): batch 64, observation 33,
action 7, hidden 128-128-128 SELU, replay of 5000 random transitions sampled uniformly.

Usage: /usr/bin/python3 bench/sac/peer_pytorch.py [--threads 1] [--steps 300] [--blocks 7]
Prints the median and the 10/90th percentiles of steps/s over the blocks.
Needs Debian's python3-torch (1.13, the same version as libtorch-dev).
"""
import argparse
import math
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def mlp(inp, hidden, out):
    layers, w = [], inp
    for h in hidden:
        layers += [nn.Linear(w, h), nn.SELU()]
        w = h
    layers.append(nn.Linear(w, out))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    def __init__(self, obs, act, hidden):
        super().__init__()
        self.net, self.act = mlp(obs, hidden, 2 * act), act

    def forward(self, s):
        out = self.net(s)
        return out[:, : self.act], out[:, self.act:].clamp(-20.0, 2.0)


class Critic(nn.Module):
    def __init__(self, obs, act, hidden):
        super().__init__()
        self.net = mlp(obs + act, hidden, 1)

    def forward(self, s, a):
        return self.net(torch.cat([s, a], 1)).squeeze(1)


def sample(mu, log_std):
    eps = torch.randn_like(mu)
    u = mu + log_std.exp() * eps
    logp = (-0.5 * eps.pow(2) - log_std - 0.5 * math.log(2 * math.pi)).sum(1)
    logp = logp - (2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))).sum(1)
    return torch.tanh(u), logp


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--blocks", type=int, default=7)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(3)
    O, A, B, H = 33, 7, 64, [128, 128, 128]
    gamma, tau, target_entropy = 0.99, 0.001, -2.0
    actor, c1, c2 = Actor(O, A, H), Critic(O, A, H), Critic(O, A, H)
    t1, t2 = Critic(O, A, H), Critic(O, A, H)
    t1.load_state_dict(c1.state_dict())
    t2.load_state_dict(c2.state_dict())
    for p in list(t1.parameters()) + list(t2.parameters()):
        p.requires_grad_(False)
    log_alpha = torch.zeros(1, requires_grad=True)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=3e-4)
    critic_opt = torch.optim.Adam(list(c1.parameters()) + list(c2.parameters()), lr=3e-4)
    alpha_opt = torch.optim.Adam([log_alpha], lr=5e-5)
    critic_params = list(c1.parameters()) + list(c2.parameters())

    N = 5000
    S, Au, R = torch.randn(N, O), torch.tanh(torch.randn(N, A)), torch.randn(N)
    S2, D = torch.randn(N, O), (torch.arange(N) % 500 == 499).float()

    def step():
        idx = torch.randint(0, N, (B,))
        s, a, r, s2, d = S[idx], Au[idx], R[idx], S2[idx], D[idx]
        alpha = log_alpha.detach().exp()
        with torch.no_grad():
            a2, lp2 = sample(*actor(s2))
            y = r + gamma * (1 - d) * (torch.min(t1(s2, a2), t2(s2, a2)) - alpha * lp2)
        loss = F.mse_loss(c1(s, a), y) + F.mse_loss(c2(s, a), y)
        critic_opt.zero_grad()
        loss.backward()
        critic_opt.step()
        for p in critic_params:
            p.requires_grad_(False)
        a_new, lp = sample(*actor(s))
        actor_loss = (alpha * lp - torch.min(c1(s, a_new), c2(s, a_new))).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()
        for p in critic_params:
            p.requires_grad_(True)
        alpha_loss = -(log_alpha * (lp.detach() + target_entropy)).mean()
        alpha_opt.zero_grad()
        alpha_loss.backward()
        alpha_opt.step()
        with torch.no_grad():
            for tn, cn in ((t1, c1), (t2, c2)):
                for pt, pc in zip(tn.parameters(), cn.parameters()):
                    pt.mul_(1 - tau).add_(pc, alpha=tau)

    for _ in range(20):
        step()
    rates = []
    for _ in range(args.blocks):
        t0 = time.perf_counter()
        for _ in range(args.steps):
            step()
        rates.append(args.steps / (time.perf_counter() - t0))
    rates.sort()
    q = statistics.quantiles(rates, n=10) if len(rates) >= 2 else [rates[0]] * 9
    print(f"pytorch {torch.__version__} eager, threads {args.threads}: "
          f"median {statistics.median(rates):.1f} steps/s (p10 {q[0]:.1f}, p90 {q[-1]:.1f}) "
          f"over {args.blocks} blocks of {args.steps}")


if __name__ == "__main__":
    main()

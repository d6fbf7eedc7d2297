"""The attention blueprint policy: object-centric extractor, policy head, value head.

Extractor (the paper's): tokens (B, M, 14) -> lengths scaled by `length_scale` (1: the
paper's metres) -> two-layer MLP embedding -> `n_attention` attention blocks (q, k, v
linear, scaled dot-product attention over the valid tokens, output linear, residual,
feed-forward) -> features (B, M, feature_dim).

Policy head (the paper's): branch 1 turns each token into an object logit (cliffs, padding and
blocks outside a block budget masked); branch 2 concatenates the features with branch 1's
probabilities, pools them into one vector with an attention whose query is trained, and MLPs
give categorical distributions over the y, z and angle bins. With `autoregressive=True` the
bin MLPs also see the features of the *chosen* block, so where to put a block can depend on
which block it is.

Value head: mean of the valid tokens' features -> two-layer MLP -> value.

Architectures: "shared" (one extractor, policy and value heads) and "dual" (a policy extractor
with the policy head and an auxiliary value head, and a separate value extractor), as PPG.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import torch
from torch import nn
from torch.nn import functional as F

from bridgecraft.env import observation as tokens

MASKED_LOGIT = -1e9  # finite, so that masked entries give 0 probability and no NaN


@dataclass(frozen=True)
class PolicyConfig:
    num_y: int
    num_z: int
    num_angle: int
    arch: Literal["shared", "dual"] = "shared"
    feature_dim: int = 64
    n_attention: int = 3
    autoregressive: bool = False
    # Positions and linear velocities are multiplied by this before the embedding. In metres
    # (1, the paper's state) one 5 mm action bin moves an input by 0.005, which freshly
    # initialised layers barely resolve; 20 measures lengths in block thicknesses. A staged
    # block's reset token is scaled with them (-20 there, -1 in its angles): still a value
    # no block in the valley has, which is all the token needs.
    length_scale: float = 1.0
    object_dim: int = tokens.OBJECT_DIM

    def __post_init__(self) -> None:
        if self.arch not in ("shared", "dual"):
            raise ValueError(f"arch must be 'shared' or 'dual', got {self.arch!r}")
        if not self.length_scale > 0:
            raise ValueError(f"length_scale must be > 0, got {self.length_scale}")
        if self.n_attention < 1 or self.feature_dim < 1:
            raise ValueError(f"n_attention and feature_dim must be >= 1, got {self}")

    def to_dict(self) -> dict:
        return asdict(self)


def mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class AttentionBlock(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.qkv = nn.Linear(dim, 3 * dim)  # the q, k and v projections in one matmul
        self.out = nn.Linear(dim, dim)
        self.norm_attention = nn.LayerNorm(dim)
        self.feed_forward = mlp([dim, dim, dim])  # the paper gives no width; dim is cheapest
        self.norm_feed_forward = nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        query, key, value = self.qkv(x).chunk(3, dim=-1)
        attended = self.out(F.scaled_dot_product_attention(query, key, value,
                                                           attn_mask=valid[:, None, :]))
        x = self.norm_attention(x + attended)
        return self.norm_feed_forward(x + self.feed_forward(x))


def sees_sizes(policy) -> bool:
    """Whether the policy's tokens carry each block's length (BridgeSizes-v0's), so that its
    envs must show them; the paper's tokens do not. An agent of another kind (anything with
    `act`, as `evaluate` takes, without a PolicyConfig) is given the paper's tokens."""
    config = getattr(policy, "config", None)
    return getattr(config, "object_dim", tokens.OBJECT_DIM) == tokens.SIZED_OBJECT_DIM


class Extractor(nn.Module):
    def __init__(self, config: PolicyConfig):
        super().__init__()
        dim = config.feature_dim
        self.embed = nn.Sequential(mlp([config.object_dim, dim, dim]), nn.ReLU())
        self.blocks = nn.ModuleList(AttentionBlock(dim) for _ in range(config.n_attention))
        scale = torch.ones(config.object_dim)
        if config.length_scale != 1.0:
            scale[tokens.POSITION] = scale[tokens.LINEAR_VELOCITY] = config.length_scale
            if config.object_dim > tokens.LENGTH_COLUMN:  # a block's length, in metres too
                scale[tokens.LENGTH_COLUMN] = config.length_scale
        # Not saved in state dicts: it follows from the config, and older files lack it.
        self.register_buffer("input_scale", scale, persistent=False)

    def forward(self, obs: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        x = self.embed(obs * self.input_scale)
        for block in self.blocks:
            x = block(x, valid)
        return x


class ValueHead(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.net = mlp([dim, dim, 1])

    def forward(self, features: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        weights = valid.float().unsqueeze(-1)
        pooled = (features * weights).sum(1) / weights.sum(1).clamp(min=1.0)
        return self.net(pooled).squeeze(-1)


class FactoredDistribution:
    """pi(a) = pi(object) * prod_k pi(bin_k | object) over (object, y, z, angle).

    `bin_logits[k]` is (B, M, n_k) for the autoregressive head (one distribution per possible
    object) and (B, 1, n_k) otherwise (the same for every object); entropy and KL are exact
    in both cases."""

    def __init__(self, object_logits: torch.Tensor, bin_logits: list[torch.Tensor]):
        self.object_log_probs = torch.log_softmax(object_logits, dim=-1)  # (B, M)
        self.bin_log_probs = [torch.log_softmax(b, dim=-1) for b in bin_logits]

    @property
    def object_probs(self) -> torch.Tensor:
        return self.object_log_probs.exp()

    @staticmethod
    def _expect(per_object: torch.Tensor, object_probs: torch.Tensor) -> torch.Tensor:
        """E over the object choice of a per-object quantity (B, M), or (B, 1) if shared."""
        if per_object.shape[1] == 1:
            return per_object[:, 0]
        return (per_object * object_probs).sum(-1)

    def _bins_for(self, log_probs: torch.Tensor, objects: torch.Tensor) -> torch.Tensor:
        if log_probs.shape[1] == 1:
            return log_probs[:, 0]
        return log_probs[torch.arange(len(objects), device=objects.device), objects]

    def sample(self, deterministic: bool = False) -> torch.Tensor:
        if deterministic:
            objects = self.object_log_probs.argmax(-1)
        else:
            objects = torch.distributions.Categorical(logits=self.object_log_probs).sample()
        bins = []
        for log_probs in self.bin_log_probs:
            chosen = self._bins_for(log_probs, objects)
            bins.append(chosen.argmax(-1) if deterministic else
                        torch.distributions.Categorical(logits=chosen).sample())
        return torch.stack([objects, *bins], dim=-1)

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        objects = actions[:, 0]
        total = self.object_log_probs.gather(1, objects[:, None]).squeeze(1)
        for k, log_probs in enumerate(self.bin_log_probs):
            chosen = self._bins_for(log_probs, objects)
            total = total + chosen.gather(1, actions[:, k + 1, None]).squeeze(1)
        return total

    def entropy(self) -> torch.Tensor:
        probs = self.object_probs
        total = -(probs * self.object_log_probs).sum(-1)
        for log_probs in self.bin_log_probs:
            total = total + self._expect(-(log_probs.exp() * log_probs).sum(-1), probs)
        return total

    def kl_from(self, old: FactoredDistribution) -> torch.Tensor:
        """KL(old || self), exact over the whole factored distribution."""
        old_probs = old.object_probs
        total = (old_probs * (old.object_log_probs - self.object_log_probs)).sum(-1)
        for old_lp, new_lp in zip(old.bin_log_probs, self.bin_log_probs):
            total = total + self._expect((old_lp.exp() * (old_lp - new_lp)).sum(-1), old_probs)
        return total

    def detach(self) -> FactoredDistribution:
        copy = object.__new__(FactoredDistribution)
        copy.object_log_probs = self.object_log_probs.detach()
        copy.bin_log_probs = [b.detach() for b in self.bin_log_probs]
        return copy


class PolicyHead(nn.Module):
    def __init__(self, config: PolicyConfig):
        super().__init__()
        dim = config.feature_dim
        self.autoregressive = config.autoregressive
        self.object_logit = nn.Linear(dim, 1)
        self.pool_query = nn.Parameter(torch.randn(dim) / math.sqrt(dim))
        self.pool_key = nn.Linear(dim + 1, dim)
        self.pool_value = nn.Linear(dim + 1, dim)
        bin_input = 2 * dim if config.autoregressive else dim
        self.bin_heads = nn.ModuleList(mlp([bin_input, dim, n])
                                       for n in (config.num_y, config.num_z, config.num_angle))
        # Small output layers start the policy near uniform (a common PPO practice).
        for layer in (self.object_logit, *(head[-1] for head in self.bin_heads)):
            nn.init.orthogonal_(layer.weight, gain=0.01)
            nn.init.zeros_(layer.bias)

    def forward(self, features: torch.Tensor, valid: torch.Tensor,
                selectable: torch.Tensor) -> FactoredDistribution:
        object_logits = self.object_logit(features).squeeze(-1)
        object_logits = object_logits.masked_fill(~selectable, MASKED_LOGIT)
        probs = torch.softmax(object_logits, dim=-1)
        tokens = torch.cat([features, probs.unsqueeze(-1)], dim=-1)
        scores = self.pool_key(tokens) @ self.pool_query / math.sqrt(features.shape[-1])
        weights = torch.softmax(scores.masked_fill(~valid, MASKED_LOGIT), dim=-1)
        pooled = (weights.unsqueeze(-1) * self.pool_value(tokens)).sum(1)  # (B, dim)
        if self.autoregressive:  # one bin distribution per candidate object
            context = pooled.unsqueeze(1).expand_as(features)
            bin_input = torch.cat([context, features], dim=-1)  # (B, M, 2 dim)
        else:
            bin_input = pooled.unsqueeze(1)  # (B, 1, dim)
        return FactoredDistribution(object_logits, [head(bin_input) for head in self.bin_heads])


class BlueprintPolicy(nn.Module):
    """forward(obs, valid) -> (distribution, value, auxiliary value or None)."""

    def __init__(self, config: PolicyConfig):
        super().__init__()
        self.config = config
        dim = config.feature_dim
        self.extractor = Extractor(config)
        self.policy_head = PolicyHead(config)
        self.value_head = ValueHead(dim)
        if config.arch == "dual":
            self.value_extractor = Extractor(config)
            self.aux_value_head = ValueHead(dim)

    def masks(self, obs: torch.Tensor, valid: torch.Tensor | None):
        if obs.shape[-1] != self.config.object_dim:
            raise ValueError(f"observation tokens have {obs.shape[-1]} features; this policy "
                             f"was built for {self.config.object_dim}")
        if valid is None:
            valid = torch.ones(obs.shape[:2], dtype=torch.bool, device=obs.device)
        # Blocks outside an episode's block budget are left out like padding.
        valid = valid & (obs[..., tokens.TYPE_COLUMN] != tokens.UNAVAILABLE_TYPE)
        selectable = valid & (obs[..., tokens.TYPE_COLUMN] != tokens.CLIFF_TYPE)
        return valid, selectable

    def forward(self, obs: torch.Tensor, valid: torch.Tensor | None = None):
        valid, selectable = self.masks(obs, valid)
        features = self.extractor(obs, valid)
        distribution = self.policy_head(features, valid, selectable)
        if self.config.arch == "shared":
            return distribution, self.value_head(features, valid), None
        value = self.value_head(self.value_extractor(obs, valid), valid)
        return distribution, value, self.aux_value_head(features, valid)

    def value(self, obs: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
        valid, _ = self.masks(obs, valid)
        extractor = self.extractor if self.config.arch == "shared" else self.value_extractor
        return self.value_head(extractor(obs, valid), valid)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False):
        """Actions (B, 4), their log-probabilities and the values, without gradients."""
        distribution, value, _ = self(obs)
        actions = distribution.sample(deterministic)
        return actions, distribution.log_prob(actions), value


def value_loss(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The paper's L^V = 1/2 E[(V - V_targ)^2]."""
    return 0.5 * F.mse_loss(prediction, target)

"""``disconet``: DiscoNet's per-pixel attention fusion (the paper's f_attention and weighted sum)."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs, zero_absent
from latcoop.core.errors import ConfigError
from latcoop.core.registry import register


@register("fuser", "disconet")
class DiscoNetFuser(nn.Module):
    """Per-pixel softmax attention over the ego and its present neighbours, then a weighted sum.

    The attention network is a stack of 1x1 conv (+BN) + ReLU layers on concat(ego, candidate)
    ending in one logit per pixel: ``2C -> hidden[0] -> ... -> hidden[-1] -> 1`` (the paper uses
    hidden = [128, 32, 8]). Logits of the ego (from (ego, ego)) and of every present neighbour are
    softmaxed over the candidates at each pixel (absent slots get -inf, so weight exactly 0) and
    fused = sum_a w_a * F_a, which is the paper's H_i = sum_j W_j ⊙ F_j + W_i ⊙ F_i.

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``).
        hidden: widths of the attention net's hidden 1x1 convs.
        batch_norm: BatchNorm after each hidden conv (as DiscoNet does).
    """

    stage = "feature"
    uses_neighbours = True
    has_attention = True

    def __init__(self, channels: int, hidden: list[int] = (128, 32, 8), batch_norm: bool = True) -> None:
        super().__init__()
        hidden = [int(h) for h in hidden]
        if not hidden or min(hidden) < 1:
            raise ConfigError(f"fuser.hidden must be a non-empty list of positive widths, got {hidden}.")
        self.channels = channels
        layers: list[nn.Module] = []
        width = 2 * channels
        for out in hidden:
            layers.append(nn.Conv2d(width, out, kernel_size=1, bias=not batch_norm))
            if batch_norm:
                layers.append(nn.BatchNorm2d(out))
            layers.append(nn.ReLU(inplace=True))
            width = out
        layers.append(nn.Conv2d(width, 1, kernel_size=1))
        self.net = nn.Sequential(*layers)

    def attention(self, ego: Tensor, candidate: Tensor) -> Tensor:
        """The paper's f_attention: ego [E, C, h, w], candidate [E, C, h, w] -> logits [E, 1, h, w].

        Unnormalised; the fuser softmaxes them over the candidates. Compensators (FASE) call this
        to get W(t) = f_attention(F_i(t0), F_j(t)) for their history frames.
        """
        if ego.shape != candidate.shape or ego.dim() != 4 or ego.shape[1] != self.channels:
            raise ConfigError(
                f"fuser disconet attention needs ego and candidate both [E, {self.channels}, h, w], got "
                f"{list(ego.shape)} and {list(candidate.shape)}."
            )
        return self.net(torch.cat([ego, candidate], dim=1))

    def weights(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """Softmax weights [B, 1+J, 1, h, w] (ego first); 0 on absent slots, 1 in sum per pixel.

        ``attention`` [B, J, 1, h, w], if given, replaces the neighbours' logits (entries of absent
        slots are ignored); the ego's logit is always computed from (ego, ego).
        """
        check_feature_inputs("disconet", self.channels, ego, neighbours, mask, attention)
        b, j = mask.shape
        h, w = ego.shape[-2:]
        if attention is None:
            # One network call on the ego pair and on present links only, so garbage in absent
            # slots never reaches the network (nor BatchNorm's batch statistics).
            ego_links = ego[:, None].expand(-1, j, -1, -1, -1)[mask]
            logits = self.attention(
                torch.cat([ego, ego_links], dim=0), torch.cat([ego, neighbours[mask]], dim=0)
            )
            ego_logit, link_logits = logits[:b], logits[b:]
            neighbour_logits = ego.new_full((b, j, 1, h, w), float("-inf"))
            neighbour_logits[mask] = link_logits
        else:
            ego_logit = self.attention(ego, ego)
            neighbour_logits = attention.masked_fill(~mask[:, :, None, None, None], float("-inf"))
        logits = torch.cat([ego_logit[:, None], neighbour_logits], dim=1)
        return torch.softmax(logits, dim=1)

    def forward(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J], attention [B, J, 1, h, w]?
        -> fused [B, C, h, w]."""
        weights = self.weights(ego, neighbours, mask, attention)
        agents = torch.cat([ego[:, None], zero_absent(neighbours, mask)], dim=1)
        return (weights * agents).sum(dim=1)

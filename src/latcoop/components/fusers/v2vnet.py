"""``v2vnet``: V2VNet-style multi-round message passing with a ConvGRU update."""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.fusers._common import check_feature_inputs, stack_agents
from latcoop.core.errors import ConfigError
from latcoop.core.registry import register
from latcoop.core.tensors import put_rows


class ConvGRUCell(nn.Module):
    """A convolutional GRU cell: h' = (1 - z) * h + z * tanh(conv([x, r * h]))."""

    def __init__(self, channels: int, kernel_size: int = 3) -> None:
        super().__init__()
        pad = kernel_size // 2
        self.gates = nn.Conv2d(2 * channels, 2 * channels, kernel_size, padding=pad)
        self.candidate = nn.Conv2d(2 * channels, channels, kernel_size, padding=pad)

    def forward(self, x: Tensor, h: Tensor) -> Tensor:
        """x (input message) and h (state), both [N, C, h, w] -> new state [N, C, h, w]."""
        update, reset = torch.sigmoid(self.gates(torch.cat([x, h], dim=1))).chunk(2, dim=1)
        candidate = torch.tanh(self.candidate(torch.cat([x, reset * h], dim=1)))
        return (1 - update) * h + update * candidate


@register("fuser", "v2vnet")
class V2VNetFuser(nn.Module):
    """``rounds`` rounds of message passing among the ego and its present neighbours.

    Every present agent a keeps a state s_a (initially its feature, all in the ego's current frame:
    neighbours arrive already warped there). Each round, a receives the mean of the *other* present
    agents' states (zeros if it is alone) and updates s_a = ConvGRU(message, s_a); one GRU is shared
    by all agents and rounds. The fused map is the ego's final state. Absent slots never send nor
    receive. Unlike V2VNet, the agents exchange states in the ego's frame (we do not have the
    neighbour-to-neighbour poses), which is equivalent for the ego's field of view.

    Args:
        channels: C of the collaboration layer (``${encoder.channels}``).
        rounds: message-passing rounds (V2VNet uses 3).
        kernel_size: the ConvGRU's conv kernel.
    """

    stage = "feature"
    uses_neighbours = True
    has_attention = False

    def __init__(self, channels: int, rounds: int = 3, kernel_size: int = 3) -> None:
        super().__init__()
        if rounds < 1 or kernel_size < 1 or kernel_size % 2 == 0:
            raise ConfigError(
                f"fuser v2vnet needs rounds >= 1 and an odd kernel_size, got rounds={rounds}, "
                f"kernel_size={kernel_size}."
            )
        self.channels = channels
        self.rounds = rounds
        self.gru = ConvGRUCell(channels, kernel_size)

    def forward(
        self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None
    ) -> Tensor:
        """ego [B, C, h, w], neighbours [B, J, C, h, w], mask [B, J] -> fused [B, C, h, w]."""
        check_feature_inputs("v2vnet", self.channels, ego, neighbours, mask, attention)
        states, present = stack_agents(ego, neighbours, mask)  # [B, A, C, h, w], absent = 0
        others = (present.sum(dim=1, keepdim=True) - 1).clamp(min=1).to(ego.dtype)  # [B, 1]
        for r in range(self.rounds):  # a fixed, small number of rounds
            # absent states are exactly 0, so the total only holds present agents
            total = states.sum(dim=1, keepdim=True)
            messages = (total - states) / others[:, :, None, None, None]
            if r == self.rounds - 1:
                break
            updated = self.gru(messages[present], states[present])  # present agents only
            states = put_rows(torch.zeros_like(states), (present,), updated)
        # in the last round only the ego's update reaches the output, so only it is computed
        return self.gru(messages[:, 0], states[:, 0])

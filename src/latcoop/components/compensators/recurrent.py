# Over 300 lines: Algorithm 1 is one recurrence (warm-up, roll-out, read-out, flow and state
# warping) over shared LSTM states; the cell and time modulation already live in their own files.
"""The shared engine of ``ve``, ``fase`` and ``syncnet``: Algorithm 1 of the paper, per-link tau.

Not registered itself; the three components are thin subclasses that fix ``symbiotic`` and their
defaults. Timeline for one link with latency tau (frames) and k received frames
``F(t0-tau-k+1) .. F(t0-tau)``:

1. warm-up: k LSTM steps over ``e = F(t)`` (VE) or ``e = F(t) | W(t)`` with
   ``W(t) = attention_fn(F_i(t0), F(t))`` (FASE), giving the state after the newest frame t0-tau;
2. roll-out: for t = t0-tau+1 .. t0-1 (tau-1 steps), ``F~(t) = d_F(h(t-1))``,
   ``W~(t) = d_W(h_W(t-1))``, fed back as the next input ``e = F~(t) | W~(t)``;
3. read-out: ``F~(t0) = d_F(h(t0-1))``, ``W~(t0) = d_W(h_W(t0-1))``; then optional time
   modulation against the newest received ``F(t0-tau)``, ``W(t0-tau)``.

So tau = 1 is a one-step-ahead prediction straight from the warm-up state (no feed-back step), and
tau = 0 returns the newest received feature (and its attention) exactly.

Two choices, each a constructor key, turn the paper's plain form into one that starts as the
identity and learns a correction (``warp=false, residual=false, frame_differences=false`` is the paper's form,
kept for the ablation):

- ``residual``: each step *adds* ``d_F(h)`` to the previous estimate, starting from the newest
  received map, and the decoders' last layers start at zero. So an untrained compensator returns
  the stale map exactly (it equals ``none``) and training only has to learn what moved.
- ``frame_differences``: the LSTM also reads ``F(t) - F(t-1)`` (zero for the oldest frame; the
  estimate's own change during the roll-out): the motion is in the differences.

A third, ``warp``, changes what the estimator outputs: besides the (residual) change, each step
predicts a flow (cells per frame, zero-initialised) and the estimate is the newest received map
*moved* along the accumulated flow (bilinear sampling, once per step from the newest map, so the
blur does not compound), plus the learnt change. Regressing a moved car's feature from an LSTM
state gives a blur; moving it keeps it sharp (docs/compensators.md).

A fourth, ``correlation``, gives the LSTM the displacement itself: a local cost volume of each
frame against the one before (:mod:`.correlation`; the estimate against the previous estimate in
the roll-out), where a car that moved by v cells peaks at channel v. Frame differences only say
that something changed.

A fifth, ``warp_state`` (with ``warp``), moves the LSTM's hidden and cell states along each step's
flow before the next step, as the estimate moved: the state that learnt a car's velocity travels
with the car, so the next step reads the velocity where the car now is instead of having to shift
its memory through 3x3 gate convolutions (TrajGRU-style warped recurrence).

A sixth, ``lstm_stride``, runs the LSTM on a coarser grid: each step's (squeezed) input is
average-pooled by the stride before the gates, and each decoder's 3x3 conv reads the coarse state,
its output upsampled (bilinear) before the decoder's last 1x1 conv, so the flow, the change and the
moved map keep the feature map's resolution. At stride 2 the gates and decoders see a quarter of
the cells.

A batch with different taus rolls to the largest one; the links still rolling shrink at every step
and each link keeps the read-out of its own step, so no loop runs over links and a link costs only
its own tau. No batch-statistics layers are used, so links never influence each other.
"""

from __future__ import annotations

from typing import Optional

import torch
from torch import Tensor, nn

from latcoop.components.compensators.correlation import local_correlation
from latcoop.components.compensators.inputs import check_feature_inputs, frame_attention
from latcoop.components.compensators.pyramid_lstm import LSTMState, PyramidConvLSTMCell
from latcoop.components.compensators.time_modulation import TimeModulation
from latcoop.core.errors import ConfigError
from latcoop.core.records import AttentionFn, Compensated
from latcoop.core.resample import avg_pool, upsample_bilinear
from latcoop.core.tensors import put_rows
from latcoop.geometry.warp import sample_flow
from latcoop.latency.frames import MAX_TAU


def _decoder(hidden: int, out_channels: int, zero: bool = False) -> nn.Module:
    """d_F / d_W: hidden state -> estimated map (3x3 conv, ReLU, 1x1 conv; no output activation).

    ``zero``: the last layer starts at zero (a residual decoder then starts as "no change").
    """
    last = nn.Conv2d(hidden, out_channels, 1)
    if zero:
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)
    return nn.Sequential(nn.Conv2d(hidden, hidden, 3, padding=1), nn.ReLU(inplace=True), last)


class RecurrentCompensator(nn.Module):
    """Pyramid conv-LSTM estimation of the neighbour's current feature (and attention).

    Args:
        channels: C of the collaboration-layer feature (``${encoder.channels}``).
        history: k received frames per link (``${data.history}``).
        hidden: hidden/cell channels of each LSTM branch.
        scales: pyramid levels of the gate convs (1 = plain conv-LSTM, the single-scale ablation).
        kernel_size: odd kernel of the gate convs.
        time_modulation: blend the estimate with the newest received map by a learnt confidence
            (None: the kind's default, true for ``syncnet`` only).
        max_tau: latency (frames) that maps to 1.0 in the latency map T of time modulation.
        modulation_hidden: channels of the time-modulation CNNs m_F, m_W.
        residual: estimate = previous estimate + d(h), from the newest map, zero-initialised d
            (starts equal to ``none``); false: estimate = d(h) (the paper's form).
        frame_differences: the LSTM also reads each frame's difference to the previous one.
        confidence_bias: initial logit of the time-modulation confidence M (-2: M = 0.12, trust the
            stale map at first; 0: M = 0.5).
        input_width: a 1x1 conv squeezes the LSTM input e to this many channels before the gates
            (0 = none, the paper's form). The gate convs dominate the cost, and they scale with
            their input width: at C = 64 with frame differences, 16 makes each step ~4x cheaper.
        warp: each step also predicts a flow and the estimate is the newest map moved along the
            accumulated flow (plus the learnt change); false: the change alone (with ``residual``).
        max_flow: the largest flow of one step, in cells per frame (a tanh bound; 2 cells of 2 m
            per 0.2 s frame is 20 m/s).
        correlation: radius (cells) of the cost volume of each frame against the previous one that
            the LSTM also reads ((2r+1)^2 channels); 0 = none (the paper's form).
        warp_state: with ``warp``, the roll-out also moves the LSTM states along each step's flow.
        erase: with ``warp``, the moved map is also multiplied by a learnt gate in [0, 1] (one per
            cell, 1 at the start), so that the cells a car has left can be cleared instead of having
            to be cancelled by the change; false: no gate.
        shared_squeeze: with ``input_width`` and two branches (FASE, SyncNet), both branches read
            one squeezed input; false: each branch squeezes ``e`` with its own 1x1 conv, as each of
            the paper's branches reads ``e`` through its own convolutions (one 16-channel squeeze
            then no longer has to serve the attention loss and the feature loss at once).
        fuse_attention: FASE/SyncNet hand the fuser their estimated attention W~ (the paper's form);
            false: W~ is still estimated and supervised, but the fuser computes the attention of the
            estimated feature itself, as for VE, so the detection loss also reaches the feature
            estimate through the fuser's attention network.
        feature_reads_attention: FASE/SyncNet's feature branch reads ``e = F | W`` as the attention
            branch does (the paper's form); false: it reads ``F`` alone (with its differences), as
            VE's does, and only the attention branch reads ``W`` (through a squeeze of its own).
        lstm_stride: the LSTM runs on a grid this many times coarser (its squeezed input
            average-pooled, the decoders' hidden layer upsampled before their last 1x1 conv); 1 = the
            feature map's grid (the paper's form).
    """

    level = "feature"
    passthrough = False
    component_name = "recurrent"  # the registered name, for error messages
    symbiotic = False  # True: FASE's dual branch (feature + attention): reads attention_fn, estimates it
    default_time_modulation = False  # time_modulation when the config leaves it null

    def __init__(
        self,
        channels: int,
        history: int,
        hidden: int = 64,
        scales: int = 3,
        kernel_size: int = 3,
        time_modulation: Optional[bool] = None,
        max_tau: int = MAX_TAU,
        modulation_hidden: int = 32,
        residual: bool = True,
        frame_differences: bool = True,
        confidence_bias: float = -2.0,
        input_width: int = 0,
        warp: bool = True,
        max_flow: float = 2.0,
        correlation: int = 0,
        warp_state: bool = False,
        erase: bool = False,
        shared_squeeze: bool = True,
        fuse_attention: bool = True,
        feature_reads_attention: bool = True,
        lstm_stride: int = 1,
    ) -> None:
        super().__init__()
        for key, value in (
            ("channels", channels),
            ("history", history),
            ("hidden", hidden),
            ("max_tau", max_tau),
            ("modulation_hidden", modulation_hidden),
            ("input_width", input_width + 1),
            ("correlation", correlation + 1),
            ("lstm_stride", lstm_stride),
        ):
            if value < 1:
                raise ConfigError(f"compensator.{key}={value}: it must be a positive integer.")
        if warp and not max_flow > 0:
            raise ConfigError(f"compensator.max_flow={max_flow}: it must be positive (cells per frame).")
        if warp_state and not warp:
            raise ConfigError(
                "compensator.warp_state=true moves the LSTM states along the estimate's flow, which needs "
                "compensator.warp=true; set both, or warp_state=false."
            )
        if erase and not warp:
            raise ConfigError(
                "compensator.erase=true gates the map moved along the flow, which needs compensator.warp=true; "
                "set both, or erase=false."
            )
        self.warp, self.max_flow, self.warp_state = bool(warp), float(max_flow), bool(warp_state)
        if time_modulation is None:  # the kind's own default: SyncNet is FASE with time modulation
            time_modulation = self.default_time_modulation
        self.channels, self.history, self.time_modulation = channels, history, bool(time_modulation)
        self.residual, self.frame_differences = bool(residual), bool(frame_differences)
        self.correlation = int(correlation)
        self.lstm_stride = int(lstm_stride)
        self.fuse_attention = bool(fuse_attention)
        # the feature branch leaves out e's last channel, W (feature_reads_attention=false)
        self.feature_skips_attention = self.symbiotic and not feature_reads_attention
        # e = F (| F - F_prev) (| cost volume) (| W for FASE), optionally squeezed by a 1x1 conv
        # (shared by both branches)
        in_channels = channels * (2 if self.frame_differences else 1) + (1 if self.symbiotic else 0)
        in_channels += (2 * self.correlation + 1) ** 2 if self.correlation else 0
        feature_in = in_channels - (1 if self.feature_skips_attention else 0)
        self.squeeze: nn.Module = nn.Identity()
        self.squeeze_attention: Optional[nn.Module] = None  # the attention branch's own (shared_squeeze=false)
        if input_width > 0:
            self.squeeze = _squeeze(feature_in, input_width)
            if self.symbiotic and (not shared_squeeze or self.feature_skips_attention):
                self.squeeze_attention = _squeeze(in_channels, input_width)
            in_channels = feature_in = input_width
        self.cell_feature = PyramidConvLSTMCell(feature_in, hidden, scales, kernel_size)
        self.decode_feature = _decoder(hidden, channels, zero=self.residual or self.warp)
        # the flow is read from the feature branch's state and moves feature and attention alike
        self.decode_flow = _decoder(hidden, 2, zero=True) if self.warp else None
        # zero-initialised: the gate starts at exactly 1 (the compensator still starts equal to none)
        self.decode_erase = _decoder(hidden, 1, zero=True) if erase else None
        self.modulate_feature = (
            TimeModulation(channels, modulation_hidden, max_tau, confidence_bias) if time_modulation else None
        )
        if self.symbiotic:
            self.cell_attention = PyramidConvLSTMCell(in_channels, hidden, scales, kernel_size)
            self.decode_attention = _decoder(hidden, 1, zero=self.residual or self.warp)
            self.modulate_attention = (
                TimeModulation(1, modulation_hidden, max_tau, confidence_bias) if time_modulation else None
            )

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None
    ) -> Compensated:
        """history [E,k,C,h,w] (warped to the ego's now, oldest first), tau [E], ego [E,C,h,w]."""
        check_feature_inputs(self.component_name, history, tau, ego, self.channels, self.history)
        E = history.shape[0]
        newest = history[:, -1]
        with_attention = self.symbiotic and attention_fn is not None
        max_tau = int(tau.max()) if E else 0
        if max_tau == 0:  # nothing to estimate: the newest frame (and the attention the fuser would compute)
            return Compensated(
                feature=newest, attention=attention_fn(ego, newest) if with_attention else None,
                fuse_attention=self.fuse_attention,
            )
        received_attention = frame_attention(attention_fn, ego, history) if with_attention else None
        newest_attention = received_attention[:, -1] if with_attention else None

        feature, attention, flow = self._roll_out(history, received_attention, tau, max_tau)
        stale = (tau == 0).view(-1, 1, 1, 1)
        estimate, confidence = torch.where(stale, newest, feature), None
        if self.modulate_feature is not None:
            feature, confidence = self.modulate_feature(feature, newest, tau, with_confidence=True)
            if with_attention:
                attention = self.modulate_attention(attention, newest_attention, tau)
        feature = torch.where(stale, newest, feature)
        if with_attention:
            attention = torch.where(stale, newest_attention, attention)
        return Compensated(
            feature=feature,
            attention=attention if with_attention else None,
            estimate=estimate if self.modulate_feature is not None else None,
            confidence=confidence,
            flow=flow,
            fuse_attention=self.fuse_attention,
        )

    def _inputs(self, feature: Tensor, previous: Optional[Tensor], attention: Optional[Tensor]) -> Tensor:
        """The LSTM input e before the squeeze: F (VE), F | W (FASE), F | 0 (FASE beside a fuser
        without attention), with F - F_prev after F when ``frame_differences`` and the cost volume of
        F against F_prev when ``correlation`` (both zero without a previous frame)."""
        parts = [feature]
        if self.frame_differences:
            parts.append(feature - previous if previous is not None else torch.zeros_like(feature))
        if self.correlation:
            parts.append(
                local_correlation(feature, previous, self.correlation)
                if previous is not None
                else feature.new_zeros(feature.shape[0], (2 * self.correlation + 1) ** 2, *feature.shape[-2:])
            )
        if self.symbiotic:
            if attention is None:
                attention = feature.new_zeros(feature.shape[0], 1, *feature.shape[-2:])
            parts.append(attention)
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)

    def _read_out(
        self, decoder: nn.Module, hidden: Tensor, previous: Tensor, moved: Optional[Tensor] = None
    ) -> Tensor:
        """The next estimate: moved + d(h) (warp), previous + d(h) (residual) or d(h) (the paper's form)."""
        change = self._decode(decoder, hidden, previous)
        if moved is not None:
            return moved + change
        return previous + change if self.residual else change

    def _decode(self, decoder: nn.Module, hidden: Tensor, like: Tensor) -> Tensor:
        """``decoder(hidden)`` on the grid of the map ``like``: with ``lstm_stride``, the decoder's 3x3
        conv and ReLU run on the LSTM's grid, and their output is upsampled (bilinear) before its
        last, 1x1 conv, so the map it decodes is as fine as ``like``'s."""
        if self.lstm_stride == 1:
            return decoder(hidden)
        body = upsample_bilinear(decoder[:-1](hidden), like.shape[-2:])
        return decoder[-1](body)

    def _flow(self, hidden: Tensor, total: Optional[Tensor], like: Tensor) -> tuple[Tensor, Tensor]:
        """This step's flow and the accumulated backward flow [n, 2, h, w] (cells; x then y).

        The estimate at cell p is the newest map at p + total(p). One step's flow f moves the
        previous estimate, so total'(p) = f(p) + total(p + f(p)): the flows compose exactly and
        the newest map is sampled once per read-out, whatever tau. ``like``: a map of the
        feature's grid.
        """
        step = self.max_flow * torch.tanh(self._decode(self.decode_flow, hidden, like))
        total = step if total is None else step + sample_flow(total, step, padding="border")
        return step, total

    def _erased(self, moved: Tensor, hidden: Tensor) -> Tensor:
        """The moved map times the erase gate ``1 - clamp(d_E(h), 0, 1)`` (``erase``; else unchanged)."""
        if self.decode_erase is None:
            return moved
        return moved * (1.0 - self._decode(self.decode_erase, hidden, moved).clamp(0.0, 1.0))

    def _moved_state(self, state: Optional[LSTMState], step: Optional[Tensor]) -> Optional[LSTMState]:
        """The LSTM state moved along the last step's flow, as the estimate was (``warp_state``;
        with ``lstm_stride``, the flow pooled to the state's grid and counted in its cells)."""
        if state is None or step is None or not self.warp_state:
            return state
        step = self._coarse(step) / self.lstm_stride
        return sample_flow(state[0], step, padding="border"), sample_flow(state[1], step, padding="border")

    def _coarse(self, x: Tensor) -> Tensor:
        """``x`` average-pooled to the LSTM's grid (``lstm_stride``; unchanged at 1)."""
        if self.lstm_stride == 1:
            return x
        return avg_pool(x, self.lstm_stride)

    def _step(
        self, e: Tensor, state_f: Optional[LSTMState], state_w: Optional[LSTMState], with_attention: bool
    ):
        """One LSTM step of each branch on the input e (before the squeeze; the squeezed input is
        pooled to the LSTM's grid, ``lstm_stride``)."""
        squeezed = self._coarse(self.squeeze(e[:, :-1] if self.feature_skips_attention else e))
        state_f = self.cell_feature(squeezed, state_f)
        if not with_attention:
            return state_f, None
        if self.squeeze_attention is not None:
            e_w = self._coarse(self.squeeze_attention(e))
        else:  # the squeeze both branches share, or e itself where the feature branch skips W without one
            e_w = self._coarse(e) if self.feature_skips_attention else squeezed
        return state_f, self.cell_attention(e_w, state_w)

    def _roll_out(
        self, history: Tensor, received_attention: Optional[Tensor], tau: Tensor, max_tau: int
    ) -> tuple[Tensor, Optional[Tensor], Optional[Tensor]]:
        """Warm up on the k frames, roll each link to its own tau; links with tau = 0 keep the newest map.

        Returns the estimated feature and attention and (``warp``) the accumulated flow of each link
        (zero for tau = 0).

        The links still rolling shrink at every step, so a link costs k + tau - 1 LSTM steps, not
        k + max_tau - 1: under random latency (mean 5, max 10) that halves the compensator's work.
        The links are sorted by tau (largest first), so those still rolling are always the first n
        rows: each step narrows every tensor by a slice (a view, not a copy), and the links that
        read out at a step are the slice after the ones that go on. No loop runs over links.
        """
        with_attention = received_attention is not None
        # rolling[s]: how many links have tau > s (still rolling after step s); one sync for all steps
        steps = torch.arange(max_tau + 1, device=tau.device)
        rolling = (tau.unsqueeze(0) > steps.unsqueeze(1)).sum(1).tolist()
        order = torch.argsort(tau, descending=True, stable=True)[: rolling[0]]  # the rolled links, largest tau first
        links = history[order]
        link_attention = received_attention[order] if with_attention else None
        state_f = state_w = None
        previous = None
        for q in range(links.shape[1]):  # warm-up (Algorithm 1, first loop, over all k frames)
            attention_q = link_attention[:, q] if with_attention else None
            state_f, state_w = self._step(
                self._inputs(links[:, q], previous, attention_q), state_f, state_w, with_attention
            )
            previous = links[:, q]
        newest = links[:, -1]
        newest_w = link_attention[:, -1] if with_attention else None
        flow = step_flow = moved_f = moved_w = None
        if self.warp:
            step_flow, flow = self._flow(state_f[0], None, newest)
            moved_f = self._erased(sample_flow(newest, flow), state_f[0])
            moved_w = sample_flow(newest_w, flow) if with_attention else None
        feature = self._read_out(self.decode_feature, state_f[0], newest, moved_f)  # read-out for tau = 1
        attention = None
        if with_attention:
            attention = self._read_out(self.decode_attention, state_w[0], newest_w, moved_w)
        previous = newest
        read_f, read_w, read_flow = [], [], []  # each step's read-outs, the links of largest tau last
        for step in range(1, max_tau + 1):
            if step > 1:  # roll-out: feed back the own estimate (second loop), for links with tau >= step
                n = rolling[step - 1]
                feature, previous, state_f = feature[:n], previous[:n], _rows(state_f, n)
                if with_attention:
                    attention, state_w = attention[:n], _rows(state_w, n)
                if step_flow is not None:  # the states follow the estimate they were aligned with
                    step_flow = step_flow[:n]
                    state_f, state_w = self._moved_state(state_f, step_flow), self._moved_state(state_w, step_flow)
                state_f, state_w = self._step(
                    self._inputs(feature, previous, attention), state_f, state_w, with_attention
                )
                if self.warp:
                    newest = newest[:n]
                    step_flow, flow = self._flow(state_f[0], flow[:n], newest)
                    moved_f = self._erased(sample_flow(newest, flow), state_f[0])
                    if with_attention:
                        newest_w = newest_w[:n]
                        moved_w = sample_flow(newest_w, flow)
                previous, feature = feature, self._read_out(self.decode_feature, state_f[0], feature, moved_f)
                if with_attention:
                    attention = self._read_out(self.decode_attention, state_w[0], attention, moved_w)
            done = slice(rolling[step], rolling[step - 1])  # the links with tau = step read out now
            read_f.append(feature[done])
            if self.warp:
                read_flow.append(flow[done])
            if with_attention:
                read_w.append(attention[done])

        def placed(out: Tensor, reads: list[Tensor]) -> Tensor:  # the read-outs in ``order``'s rows of out
            return put_rows(out, (order,), torch.cat(reads[::-1]))

        out_f = placed(history[:, -1], read_f)
        out_flow = placed(history.new_zeros(history.shape[0], 2, *history.shape[-2:]), read_flow) if self.warp else None
        out_w = placed(received_attention[:, -1], read_w) if with_attention else None
        return out_f, out_w, out_flow


def _squeeze(in_channels: int, width: int) -> nn.Module:
    """The 1x1 conv (and ReLU) that narrows the LSTM input to ``input_width`` channels."""
    return nn.Sequential(nn.Conv2d(in_channels, width, 1), nn.ReLU(inplace=True))


def _rows(state: Optional[LSTMState], n: int) -> Optional[LSTMState]:
    """The LSTM state of the first n links (those still rolling)."""
    return None if state is None else (state[0][:n], state[1][:n])

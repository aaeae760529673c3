"""``bev_unet``: the coperception-style convolutional BEV backbone (encoder half of a U-Net)."""

from __future__ import annotations

from torch import Tensor, nn

from latcoop.components.encoders.precision import MessagePrecision
from latcoop.core.errors import ConfigError
from latcoop.core.records import EncoderOutput
from latcoop.core.registry import register


def conv_bn_relu(in_channels: int, out_channels: int, stride: int = 1, kernel_size: int = 3) -> nn.Sequential:
    """One conv + BatchNorm + ReLU block (the conv has no bias: BN supplies it)."""
    return nn.Sequential(
        nn.Conv2d(
            in_channels, out_channels, kernel_size, stride=stride, padding=kernel_size // 2, bias=False
        ),
        nn.BatchNorm2d(out_channels),
        nn.ReLU(inplace=True),
    )


def conv_stage(in_channels: int, out_channels: int, stride: int, convs: int) -> nn.Sequential:
    """``convs`` 3x3 conv+BN+ReLU blocks; the first one carries the stage's stride."""
    blocks = [conv_bn_relu(in_channels, out_channels, stride)]
    blocks += [conv_bn_relu(out_channels, out_channels) for _ in range(convs - 1)]
    return nn.Sequential(*blocks)


@register("encoder", "bev_unet")
class BevUNetEncoder(nn.Module):
    """BEV occupancy grid -> collaboration-layer feature at 1/stride resolution, plus decoder skips.

    Layout for the default stride 8 (all conv + BN + ReLU, ``convs_per_stage`` 3x3 convs per stage):

    - stem: ``in_channels -> widths[0]`` at full resolution (stride 1),
    - stage 1: ``widths[0] -> widths[1]`` at 1/2 (stride 2),
    - stage 2: ``widths[1] -> widths[2]`` at 1/4 (stride 4),
    - collaboration stage: ``widths[2] -> channels`` at 1/8 (stride 8).

    Another power-of-2 stride adds or removes 1/2-stages: ``widths`` holds ``log2(stride)`` values
    (stride 4: stem and 1/2 stage, collaboration at 1/4; stride 16: four widths).

    Message compression (``compression = c > 0``): the collaboration feature is squeezed by a
    1x1 conv+BN+ReLU to ``channels / 2**c`` channels (:meth:`compress`, the message that goes on
    the wire, ``message_channels`` wide) and expanded back by another (:meth:`decompress`). The
    bottleneck is applied to every agent's feature, the ego's included, so all fused features live
    in the same space. ``c = 0`` means no compression (both are the identity).

    Message precision (``precision``): the message is rounded to float32 (unchanged), float16 or
    int8 with a per-channel scale (:class:`MessagePrecision`) between compress and decompress, in
    training (straight-through gradient) and evaluation alike, so the detector learns with what
    the receiver gets. Its size in bytes: ``latcoop.latency.message_size``.

    Args:
        in_channels: Z, the BEV grid's height channels (``${data.grid.z_cells}``).
        widths: stem width then the widths of the stages above the collaboration layer
            (``log2(stride)`` values: 3 for stride 8, e.g. CPU ``[8, 16, 32]``, paper ``[32, 64, 128]``).
        channels: C of the collaboration layer (CPU e.g. 64, paper 256).
        compression: c, messages carry ``channels / 2**c`` channels; 0 = none.
        stride: the collaboration layer's stride in grid cells, a power of 2 from 2 to 32
            (paper: 8; the fused map of a 128-cell grid is 16 x 16 at 8, 32 x 32 at 4).
        convs_per_stage: 3x3 convs per stage (>= 1).
        precision: the message's values on the wire: ``float32`` (default, as computed),
            ``float16`` or ``int8``.
    """

    def __init__(
        self,
        in_channels: int,
        widths: list[int],
        channels: int,
        compression: int = 0,
        stride: int = 8,
        convs_per_stage: int = 2,
        precision: str = "float32",
    ) -> None:
        super().__init__()
        widths = [int(w) for w in widths]
        if stride not in (2, 4, 8, 16, 32):
            raise ConfigError(
                f"encoder bev_unet needs a power-of-2 stride between 2 and 32 (the collaboration layer at "
                f"1/stride resolution), got encoder.stride={stride}. The paper uses 8."
            )
        stages = stride.bit_length() - 1  # log2(stride) widths: the stem, then one per stage above the collaboration layer
        if len(widths) != stages or min(widths) < 1:
            raise ConfigError(
                f"encoder.widths must hold {stages} positive widths (the stem, then every stage above the "
                f"collaboration layer) for encoder.stride={stride}, got {widths}. Example for stride 8: "
                "[8, 16, 32] (CPU) or [32, 64, 128] (paper); for stride 4: [8, 16]."
            )
        if in_channels < 1 or channels < 1 or convs_per_stage < 1:
            raise ConfigError(
                f"encoder bev_unet needs positive in_channels, channels and convs_per_stage, got "
                f"in_channels={in_channels}, channels={channels}, convs_per_stage={convs_per_stage}."
            )
        if compression < 0 or channels % (2**compression) != 0:
            raise ConfigError(
                f"encoder.compression={compression} does not fit encoder.channels={channels}: the message "
                f"has channels / 2**compression channels, which must be a whole number >= 1. Use a "
                f"compression between 0 and {(channels & -channels).bit_length() - 1}."
            )
        self.in_channels = in_channels
        self.widths = widths
        self.channels = channels
        self.compression = compression
        self.stride = stride
        self.message_channels = channels // 2**compression
        self.quantizer = MessagePrecision(precision)  # an unknown name is a ConfigError naming encoder.precision
        self.precision = self.quantizer.precision

        self.stem = conv_stage(in_channels, widths[0], 1, convs_per_stage)
        outputs = [*widths[1:], channels]
        self.stages = nn.ModuleList(
            [conv_stage(a, b, 2, convs_per_stage) for a, b in zip(widths, outputs, strict=True)]
        )
        if compression > 0:
            self.compressor = conv_bn_relu(channels, self.message_channels, kernel_size=1)
            self.decompressor = conv_bn_relu(self.message_channels, channels, kernel_size=1)
        else:
            self.compressor = nn.Identity()
            self.decompressor = nn.Identity()

    def compress(self, feature: Tensor) -> Tensor:
        """Collaboration feature [N, C, h, w] -> message [N, C / 2**c, h, w] (what is transmitted,
        rounded to ``precision``)."""
        return self.quantizer(self.compressor(feature))

    def decompress(self, message: Tensor) -> Tensor:
        """Message [N, C / 2**c, h, w] -> feature [N, C, h, w] as the receiver uses it."""
        return self.decompressor(message)

    def forward(self, bev: Tensor) -> EncoderOutput:
        """Encode BEV grids.

        Args:
            bev: [N, Z, H, W] occupancy, Z == ``in_channels``, H and W divisible by ``stride``.

        Returns:
            ``EncoderOutput(feature [N, C, H/stride, W/stride], skips)`` with one skip per width,
            highest resolution first: ``skips[i]`` = ``[N, widths[i], H/2**i, W/2**i]`` (for stride 8:
            the stem at stride 1, then strides 2 and 4). ``feature`` has passed through the message
            bottleneck (compress, round to ``precision``, decompress).
        """
        self.check_input(bev)
        x = self.stem(bev)
        skips = [x]
        for i, stage in enumerate(self.stages):
            x = stage(x)
            if i < len(self.stages) - 1:
                skips.append(x)
        feature = self.decompress(self.compress(x))
        return EncoderOutput(feature=feature, skips=skips)

    def check_input(self, bev: Tensor) -> None:
        """Raise a ConfigError naming the expected and the actual shape if ``bev`` does not fit."""
        shape = list(bev.shape)
        if bev.dim() != 4 or shape[1] != self.in_channels or shape[2] % self.stride or shape[3] % self.stride:
            raise ConfigError(
                f"encoder bev_unet expects a BEV of shape [N, {self.in_channels}, H, W] (Z = "
                f"encoder.in_channels = {self.in_channels}, H and W divisible by encoder.stride = "
                f"{self.stride}), got {shape}. "
                "Make data.grid (z_cells, range/cell) and encoder.in_channels agree."
            )

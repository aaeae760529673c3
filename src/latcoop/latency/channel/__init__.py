"""The latency channel: the one place where link latency and message drops are decided.

Every option is one class in this package, registered in the ``channel`` group:
``ideal``, ``fixed``, ``per_link``, ``exponential``, ``uniform``, ``binomial``, ``bandwidth``, and
``gilbert_elliott`` (a link's state carried over time).
"""

from latcoop.latency.channel.bandwidth import BandwidthChannel
from latcoop.latency.channel.base import Channel
from latcoop.latency.channel.binomial import BinomialChannel
from latcoop.latency.channel.exponential import ExponentialChannel
from latcoop.latency.channel.fixed import FixedChannel
from latcoop.latency.channel.gilbert_elliott import GilbertElliottChannel
from latcoop.latency.channel.ideal import IdealChannel
from latcoop.latency.channel.per_link import PerLinkChannel
from latcoop.latency.channel.uniform import UniformChannel

__all__ = [
    "BandwidthChannel",
    "BinomialChannel",
    "Channel",
    "ExponentialChannel",
    "FixedChannel",
    "GilbertElliottChannel",
    "IdealChannel",
    "PerLinkChannel",
    "UniformChannel",
]

name: disconet
channels: ${encoder.channels}
hidden: [128, 32, 8]   # the attention net: 2C -> 128 -> 32 -> 8 -> 1 (1x1 convs), as in DiscoNet
batch_norm: true

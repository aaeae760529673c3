name: v2vnet
channels: ${encoder.channels}
rounds: 3        # message-passing rounds (V2VNet uses 3)
kernel_size: 3   # the ConvGRU's conv kernel

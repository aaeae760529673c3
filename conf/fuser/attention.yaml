name: attention
channels: ${encoder.channels}
heads: 4           # must divide channels
ff_multiplier: 2   # feed-forward hidden width = ff_multiplier * channels; 0 = no FFN

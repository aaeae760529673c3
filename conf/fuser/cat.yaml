name: cat
channels: ${encoder.channels}

# The paper's (coperception / SyncNet) encoder widths: 13 -> 32@1/1, 64@1/2, 128@1/4, 256@1/8,
# messages compressed 256 -> 64 channels (c = 2) as SyncNet used.
name: bev_unet
in_channels: ${data.grid.z_cells}
widths: [32, 64, 128]
channels: 256
compression: 2
stride: 8
convs_per_stage: 2
precision: float32   # the message's values on the wire: float32 | float16 | int8

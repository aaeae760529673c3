# CPU-sized coperception-style BEV encoder (collaboration layer at 1/stride resolution).
# Narrow so that training on a 2-core CPU is practical (speeds: docs/results). The collaboration
# layer sits at 1/4 (32 x 32 cells of 2 m, the paper's cell size); the head's context blocks give
# back the receptive field after fusion (docs/fusers.md). bev_unet_paper has the paper's widths.
name: bev_unet
in_channels: ${data.grid.z_cells}
widths: [8, 16]         # stem (1/1), 1/2 stage: the decoder's skips (log2(stride) values)
channels: 64           # C of the collaboration layer (the message before compression)
compression: 0         # messages carry channels / 2**compression channels; 0 = none
stride: 4              # collaboration layer at 1/4 (2 m cells); 8 needs widths of 3 values, e.g. [8, 16, 32]
convs_per_stage: 2
precision: float32     # message values on the wire: float32 (4 bytes) | float16 (2) | int8 (1, + a float32 scale per channel)

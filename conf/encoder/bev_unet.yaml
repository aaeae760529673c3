# CPU-sized coperception-style BEV encoder (collaboration layer at 1/stride resolution).
# Narrow, one conv per stage, so that training on a 2-core CPU is practical (speeds: docs/results);
# bev_unet_paper has the paper's widths.
name: bev_unet
in_channels: ${data.grid.z_cells}
widths: [8, 16, 32]     # stem (1/1), 1/2 stage, 1/4 stage: the decoder's skips
channels: 64           # C of the collaboration layer (the message before compression)
compression: 0         # messages carry channels / 2**compression channels; 0 = none
stride: 8              # collaboration layer at 1/8 (paper); 4 needs widths of 2 values, e.g. [8, 16]
convs_per_stage: 1

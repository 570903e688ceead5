# PEGG-Net (Wang et al.): 1,384,324 parameters with RGB-D input.
name: pegg
in_channels: ${pegg.channels:${data.modality}}
activation: mish
downsampling: strided

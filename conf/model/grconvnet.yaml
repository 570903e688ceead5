# GR-ConvNet (Kumra et al. 2020): 1,900,900 parameters with RGB-D input and 32 channels.
name: grconvnet
in_channels: ${pegg.channels:${data.modality}}
channel_size: 32
dropout: 0.0

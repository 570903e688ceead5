# GR-ConvNet (Kumra et al. 2020): 1,900,900 parameters with RGB-D input and 32 channels.
# Input channels follow from data.modality (d 1, rgb 3, rgbd 4), set by GraspModule.
name: grconvnet
channel_size: 32
dropout: 0.0

# GG-CNN2 (Morrison et al. 2020): 72,484 parameters with RGB-D input.
name: ggcnn2
in_channels: ${pegg.channels:${data.modality}}

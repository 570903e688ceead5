# GG-CNN (Morrison et al. 2018): 70,196 parameters with RGB-D input.
name: ggcnn
in_channels: ${pegg.channels:${data.modality}}

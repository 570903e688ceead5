# PEGG-Net (Wang et al.): 1,384,324 parameters with RGB-D input.
# Input channels follow from data.modality (d 1, rgb 3, rgbd 4), set by GraspModule.
name: pegg
activation: mish
downsampling: strided

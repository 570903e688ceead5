# GG-CNN2 (Morrison et al. 2020): 72,484 parameters with RGB-D input.
# Input channels follow from data.modality (d 1, rgb 3, rgbd 4), set by GraspModule.
name: ggcnn2

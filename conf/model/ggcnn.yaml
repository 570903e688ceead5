# GG-CNN (Morrison et al. 2018): 70,196 parameters with RGB-D input.
# Input channels follow from data.modality (d 1, rgb 3, rgbd 4), set by GraspModule.
name: ggcnn

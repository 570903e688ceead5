# @package data
# network input: rgb (channels follow from it: d=1, rgb=3, rgbd=4)
modality: rgb

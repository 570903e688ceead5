# @package data
# network input: d (channels follow from it: d=1, rgb=3, rgbd=4)
modality: d

# @package model
# stride-1 convolutions followed by 2x2 max-pooling (same parameters as strided)
downsampling: maxpool

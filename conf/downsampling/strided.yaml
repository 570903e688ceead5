# @package model
# stride-2 convolutions between encoder stages (the paper default)
downsampling: strided

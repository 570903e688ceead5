# @package model
# PEGG-Net activation (the paper ablates mish against relu)
activation: relu

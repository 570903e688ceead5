# @package data
input_size: 64

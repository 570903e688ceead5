# @package data
input_size: 128

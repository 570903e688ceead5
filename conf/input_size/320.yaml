# @package data
input_size: 320

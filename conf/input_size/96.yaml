# @package data
input_size: 96

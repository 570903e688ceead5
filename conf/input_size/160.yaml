# @package data
input_size: 160

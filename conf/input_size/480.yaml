# @package data
input_size: 480

# @package data
input_size: 304

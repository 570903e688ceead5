# @package data
input_size: 224

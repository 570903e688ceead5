# Smooth L1 (Huber) loss summed over the four maps (the paper default)
name: smooth_l1
beta: 1.0

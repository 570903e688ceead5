# The simulator's training set (`make data-sim`): 2,400 synthetic scenes at 256 px in Jacquard's
# layout, seen like the eye-in-hand camera sees the table during an approach (camera 0.25-0.55 m
# above the table, its axis tilted up to 10 degrees), 1-4 objects on cluttered tables, read with
# the stereo-like depth. Same seed as `make data-sim`, so a missing set is generated identically.
defaults:
  - synthetic

root: ${paths.data_dir}/synthetic_sim_256
scenes: 2400
size: 256
objects: [1, 4]
background: cluttered
camera_heights: [0.25, 0.55]
tilt: 10.0
workers: 2
depth: stereo
seed: 0
input_size: 128

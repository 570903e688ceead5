# The realistic training set (`make data-real`): 1,500 scenes of `pegg-synth --preset realistic`
# (docs/synthetic.md, "Realistic sensors and scenes") at 256 px in Jacquard's layout: 1-5
# everyday, tool and household objects on plain, textured, cluttered, saturated, dark, wood and
# foam tables, bins in 30 % of scenes, 25 % shiny objects, colour jitter; cameras 0.35-0.8 m
# above the table, 35-55 degree vertical field of view, tilted up to 15 degrees; each scene seen
# by one of the stereo, structured_light and industrial sensor models, whose depth the network
# reads (depth: stereo: the `_stereo_depth.tiff` files hold the drawn sensor's depth). The
# preset supplies the objects, table, cameras and style (null below); same seed and size as
# `make data-real`, so a missing set is generated identically.
defaults:
  - synthetic

root: ${paths.data_dir}/synthetic_real_256
preset: realistic
scenes: 1500
size: 256
objects: null
background: null
workers: 2
depth: stereo
seed: 0
input_size: 128

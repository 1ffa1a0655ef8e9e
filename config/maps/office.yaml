# office floor, 30 x 20 m: rooms off a 2.4 m corridor (scripts/make_maps.py)
image: office.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

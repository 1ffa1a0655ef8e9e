# warehouse, 40 x 24 m: six rack rows, 2.6 m aisles, cross aisles (scripts/make_maps.py)
image: warehouse.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

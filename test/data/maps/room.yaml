# A small map made for the tests (not from a robot): a 5 x 3 m room of 0.1 m walls, a
# divider with a 0.8 m door, a pillar, a stub, a closed closet (top right) and an unknown
# corner (top left). map_server format.
image: room.pgm
mode: trinary
resolution: 0.05
origin: [-1.0, -0.5, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

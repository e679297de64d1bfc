# Same pixels as room_p2.pgm, binary PGM; negate given as a boolean, mode spelled out.
image: room_p5.pgm
mode: trinary
resolution: 0.5
origin: [1, -2, 0]
negate: false
occupied_thresh: 0.65
free_thresh: 0.196

image: room_p5.pgm
resolution: 0.0504
origin: [25.9, 48.5, 3.14]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

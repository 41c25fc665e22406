image: AC20-FZK-Haus_Erdgeschoss.pgm
resolution: 0.05
origin: [-1.549876, -1.549896, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary

image: fzk_erdgeschoss_s2_world.png
resolution: 0.025
origin: [-1.5, -1.55, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary

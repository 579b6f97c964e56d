# A small office floor for `explore run --map`, in ROS map_server format (drawn for mazex).
# 36x26 pixels at 0.25 m: 0 = occupied, 254 = free, 205 = unknown (read as blocked).
image: office.pgm
mode: trinary
resolution: 0.25
origin: [-4.5, -3.25, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196

# AMCL's own defaults (ROS navigation amcl: likelihood field, laser_max_beams 30, its z weights and 2 m search,
# no random-particle recovery: recovery_alpha_slow and _fast 0)
# for our GMCL nodelet with the GMCL filters off: the bench's amcl_like baseline. Particle counts as commonly
# configured (500-5000). The launch file (params:=) and gmcl_replay (--params) read this same file.
laser_model_type: likelihood_field
laser_max_beams: 30
min_particles: 500
max_particles: 5000
laser_z_hit: 0.95
laser_z_rand: 0.05
laser_sigma_hit: 0.2
laser_likelihood_max_dist: 2.0
recovery_alpha_slow: 0.0
recovery_alpha_fast: 0.0

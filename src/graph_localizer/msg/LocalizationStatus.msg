# What a localizer is doing, published latched by each localizer (graph_localizer/status, gmcl/status) so
# that exactly one of them publishes map -> odom and each knows when to take over.
Header header
uint8 IDLE=0          # no pose yet: waiting for a hand-off, /initialpose or global localization
uint8 INITIALIZING=1  # searching (global localization, or aligning a hand-off / initial pose)
uint8 TRACKING=2      # localized: the pose is valid
uint8 LOST=3          # tracking failed: the score stayed below the threshold for too long
uint8 DORMANT=4       # deliberately inactive (GMCL after a hand-off): no scan processing
uint8 state
bool publishing_tf    # this node is the one publishing map -> odom now
float32 match_score   # 0..1: fraction of scan points consistent with the map (last scan)
string localizer      # "graph_localizer", "gmcl"
geometry_msgs/PoseWithCovariance pose  # last pose of base_link in the map frame
string message        # human-readable detail (why lost, what is being waited for)

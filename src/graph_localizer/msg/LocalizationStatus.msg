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
geometry_msgs/PoseWithCovariance pose  # last pose of base_link in the map frame, with its covariance (AMCL's layout)
string message        # human-readable detail (why lost, what is being waited for)
# Added for the rviz localization panel (at the end: older publishers and subscribers keep their fields):
string event          # what happened with this status, empty if nothing. graph_localizer: "initialized",
                      # "lost" (message: the rule that fired and its figures), "recovered", "relocalization candidate"
                      # (a search's pose, awaiting confirmation), "candidate rejected", "relocalized",
                      # "hand-off received", "hand-off ignored" (tracking already), "initial pose", "storey",
                      # "reset" (time went back); gmcl: "hand-off sent", "hand-off accepted", "hand-off rejected",
                      # "hand-off timed out", "back to dormant", "woken up", "global localization",
                      # "initial pose", "new map"
float32 line_agreement  # graph_localizer: share of the scan's lines near the map's walls that run along them
                        # (slow average, 1 without lines); NaN without a pose, or for a localizer that matches
                        # no lines (gmcl)
time publishing_tf_since  # when publishing_tf last became true (zero while not publishing)

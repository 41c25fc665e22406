# The storeys the map server can serve (latched on `storeys`), sorted by elevation; `switch_storey` takes a
# name or an id of this list. A single map_server yaml is a list of one.
string[] ids         # file-name-safe ids
string[] names       # as in the IFC model
float64[] elevations # m, world z of each storey

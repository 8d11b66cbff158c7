# A tool change on the spindle.
std_msgs/Header header
string tool_id                # tool id; looked up in the tool library when segments is empty
ToolSegment[] segments        # from the holder out to the tip; empty = use the library tool `tool_id`
uint8 flutes                  # number of flutes (teeth); 0 with empty segments = the library value
float64 diameter              # cutting diameter [m]; 0 with empty segments = the library value
# A whole tool assembly (a tool not in the library, or on its own holder): empty holder_segments = the library tool's (or the model's) holder
ToolSegment[] holder_segments # holder from the spindle nose outward
int32 tool_number             # the controller's tool number; > 0 selects the library tool with that number

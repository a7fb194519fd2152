# A command an operator gave (console -> recorder), so every command lands in the bag.
std_msgs/Header header
string origin                         # who sent it: "console 127.0.0.1", "kite up", ...
string command                        # e.g. "estop", "set_mode", "set_parameter"
string target                         # node or service addressed, e.g. "controller"
string arguments                      # JSON of the arguments
bool accepted                         # what the addressed node answered
string result                         # its reason or message

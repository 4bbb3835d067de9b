# agent -> pepper_bridge: run one social action. id comes back as ActionStatus.request in every
# status of this action, so the agent never takes another command's status for its own.
string WAIT="wait"
string LOOK="look"
string WAVE="wave"
string HANDSHAKE="handshake"

string id                        # unique across agent restarts: <agent>-<n>
string action                    # one of the constants
string agent                     # the sending agent instance: the bridge obeys one agent at a time

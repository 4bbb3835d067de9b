# pepper_bridge -> a backend (the sim_human node for the sim backend): run one action or reset.
string WAIT="wait"
string LOOK="look"
string WAVE="wave"
string HANDSHAKE="handshake"
string RESET="reset"

string id                        # the bridge's id of this command
string command                   # one of the constants
string request                   # the agent's ActionCommand.id or EpisodeRequest.request it serves

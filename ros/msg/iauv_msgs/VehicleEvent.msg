# A vehicle event: kind is docked, undocked or fault; detail says more (which thrusters failed).
Header header
string kind
string detail

# The detectors the executive needs (kinds as in Detection.kind); the others may be switched off.
Header header
string[] kinds

string task
string module
string symbol

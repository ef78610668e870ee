string name
bool activated

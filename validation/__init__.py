"""dempoly validation suite (a package, so that its test modules may share names with tests/)."""

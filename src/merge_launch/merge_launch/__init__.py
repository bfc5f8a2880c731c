"""The merge graph's launcher: graph description, process supervisor, recording and fault actions."""

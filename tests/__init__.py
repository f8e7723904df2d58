"""The test suite: a package (and one per folder), so that test modules of the same name in
different folders do not collide."""

"""One module per log format, each defining ``READER`` (a LogReader, impercept.read.base).

Adding a format is adding a module here: the registry finds it, ``impercept inspect`` lists its
streams, its config table is validated with the others. A reader imports shared helpers
(impercept.read.*, impercept.read.ros.*), never another reader; readers' ``can_read`` never
overlap (modules are tried in name order).
"""

# The communication level's parts, alone (no sockets): the lease's one owner,
# the request router, the watchers' queue and decimator, the admission rule.
obms_test(test_obms_net_unit SOURCES test_lease_keeper.cpp test_request_router.cpp test_fanout.cpp test_ordering.cpp DEPS obms_daemon)
# The io side over real TCP: ordering, takeover, floods, the listen rule (issues 26, 27).
obms_test(test_obms_io_contract SOURCES test_io_contract.cpp DEPS obms_daemon obms_proto THREADED)

# maf's libraries. Dependencies point one way: the SDK <- the runtime, the SDK <- the communicators, and the
# SDK <- each domain (a domain uses another only where the concept is shared: a Crazyflie is a swarm drone).
add_subdirectory(sdk)
add_subdirectory(comm)
add_subdirectory(runtime)
add_subdirectory(swarm)
add_subdirectory(record)
add_subdirectory(viewer)
add_subdirectory(crazyflie)
add_subdirectory(hello)
# Learning drives experiments (maf train runs them tick by tick), so it uses the runtime and the records.
add_subdirectory(learning)
# The composition root: registers every library's classes, for the maf command, the Python module and the tests.
add_subdirectory(builtins)

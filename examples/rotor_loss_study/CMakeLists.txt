# Rotor-loss study on the RflySim X450 (docs/rotor_loss.md): the loss of each rotor at 10 m
# hover with the switching law, and the reduced-attitude law started at its equilibrium.
add_executable(rotor_loss_study main.cpp)
target_link_libraries(rotor_loss_study PRIVATE quadftc::sim)
target_compile_options(rotor_loss_study PRIVATE $<$<CONFIG:Debug>:-O2>)
quadftc_strict_warnings(rotor_loss_study)

idlc_generate(TARGET teleop_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/teleop.idl WARNINGS no-implicit-extensibility)

# One warnings function for every target (STYLE.md habit 11).
function(terraind_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wnull-dereference
    -Wno-missing-field-initializers  # designated initializers rely on member defaults
    -Werror)
endfunction()

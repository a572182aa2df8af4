# hwall_set_warnings(target): the warning set every hwall C++ target builds with.
function(hwall_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
endfunction()

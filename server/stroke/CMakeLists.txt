ttv_add_library(NAME stroke SRCS contact.cc mlp.cc window.cc online.cc DEPS ttv_core)

ttv_add_test(NAME stroke_tests SRCS contact_test.cc mlp_test.cc window_test.cc online_test.cc DEPS ttv_stroke)

ttv_add_benchmark(NAME stroke_benchmark SRCS mlp_benchmark.cc DEPS ttv_stroke)

ttv_add_library(NAME capture
  SRCS dataset.cc
  DEPS ttv_core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)

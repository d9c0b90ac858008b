#include "app/cli.h"

int main(int argc, char** argv) { return ttv::RunCli(argc, argv); }

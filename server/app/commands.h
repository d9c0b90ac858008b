// The subcommands; each takes the arguments after its name and returns the exit code.
#pragma once

#include <string>
#include <vector>

namespace ttv {

int RunServe(const std::vector<std::string>& args);
int RunConfig(const std::vector<std::string>& args);
int RunRig(const std::vector<std::string>& args);
int RunCalibrate(const std::vector<std::string>& args);
int RunEval(const std::vector<std::string>& args);
int RunSimulate(const std::vector<std::string>& args);
int RunPredict(const std::vector<std::string>& args);
int RunFitBounce(const std::vector<std::string>& args);
int RunFitFlight(const std::vector<std::string>& args);
int RunProcess(const std::vector<std::string>& args);
int RunRecording(const std::vector<std::string>& args);
int RunStrokes(const std::vector<std::string>& args);
int RunClassify(const std::vector<std::string>& args);
int RunVersion(const std::vector<std::string>& args);

}  // namespace ttv

// make_stage_io: a stage's config -> the StageIo of its backend (udp -> hil::UdpStageIo,
// comedi -> hil::ComediStageIo). Not opened: the run (or the e-stop) opens it.
#include <stdexcept>

#include "stages/stage_registry.hpp"

#if __has_include("hil/udp_stage_io.hpp")
#include "hil/udp_stage_io.hpp"
#define PEALAB_HAVE_UDP_STAGE_IO 1
#endif
#if __has_include("hil/comedi_stage_io.hpp")
#include "hil/comedi_stage_io.hpp"
#define PEALAB_HAVE_COMEDI_STAGE_IO 1
#endif

namespace pealab::stages {

std::unique_ptr<StageIo> make_stage_io(const StageConfig& cfg) {
  if (cfg.backend == "udp") {
#ifdef PEALAB_HAVE_UDP_STAGE_IO
    return std::make_unique<hil::UdpStageIo>(cfg.udp, cfg.calibration);
#else
    throw std::runtime_error("the udp backend is not built into this pealab");
#endif
  }
  if (cfg.backend == "comedi") {
#ifdef PEALAB_HAVE_COMEDI_STAGE_IO
    return std::make_unique<hil::ComediStageIo>(cfg.comedi, cfg.calibration);
#else
    throw std::runtime_error("the comedi backend is not built into this pealab (needs libcomedi-dev)");
#endif
  }
  throw std::invalid_argument("unknown stage backend '" + cfg.backend + "'");
}

}  // namespace pealab::stages

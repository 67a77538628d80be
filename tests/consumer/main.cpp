// Builds modes of a small box through the installed library, writes and reads them back, and
// checks the weights read back equal the ones built.
#include <freeform/freeform.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  freeform::modes::BuildSettings s;
  s.input = "box:2x1x1";
  s.modes = 6;
  s.kernel_spacing = 0.34;
  const freeform::modes::ModeSet built = freeform::modes::build_modes(s);
  freeform::io::write_mode_file(built, argv[1]);
  const freeform::modes::ModeSet read = freeform::io::read_mode_file(argv[1]);
  const auto w = read.basis.evaluate(read.quadrature.points, -1, false).W;
  const double diff = (w - built.weights).cwiseAbs().maxCoeff();
  std::printf("consumer: %ld modes, %ld quadrature points, max weight difference %.3g\n", long(read.weights.cols()),
              long(read.quadrature.size()), diff);
  return diff < 1e-10 ? 0 : 1;
}

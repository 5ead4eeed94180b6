// A user's program: links vikd::vikd from an installed copy and uses the pose manifold.
#include <vikd/core/pose_manifold.h>
#include <vikd/core/so3.h>

#include <iostream>

int main() {
  vikd::PoseManifold manifold;
  const double x[7] = {1, 2, 3, 0, 0, 0, 1};
  const double delta[6] = {0.1, 0, 0, 0, 0, 0.2};
  double y[7], back[6];
  manifold.Plus(x, delta, y);
  manifold.Minus(y, x, back);
  const double err = std::abs(back[5] - 0.2) + std::abs(back[0] - 0.1);
  std::cout << "vikd consumer: round-trip error " << err << "\n";
  return err < 1e-12 ? 0 : 1;
}

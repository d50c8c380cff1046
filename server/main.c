/* tumbler: `tumbler run SCENE.json` (placeholder until the service lands). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tumbler/engine.h"

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: tumbler run SCENE.json | tumbler serve [...]\n");
    return 2;
  }
  (void)argv;
  return 0;
}

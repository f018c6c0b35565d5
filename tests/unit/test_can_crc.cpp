// CRC-8/SAE-J1850 and the E2E profile 1 style frame CRC (DESIGN.md "CAN").
#include <gtest/gtest.h>

#include <cstring>

#include "terraind/pipeline/vehicle/crc8.hpp"

using namespace terraind::vehicle;

TEST(CanCrc, CatalogueCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(crc8_sae_j1850(reinterpret_cast<const std::uint8_t*>(s), std::strlen(s)), 0x4B);
}

// Values worked by hand with the bitwise definition (poly 0x1D, init 0xFF, xorout 0xFF):
// the empty message leaves init ^ xorout = 0x00; a single 0x00 byte: register 0xFF shifted
// eight times through the polynomial gives 0xC4, ^0xFF = 0x3B.
TEST(CanCrc, HandComputedValues) {
  EXPECT_EQ(crc8_sae_j1850(nullptr, 0), 0x00);
  const std::uint8_t zero = 0x00;
  EXPECT_EQ(crc8_sae_j1850(&zero, 1), 0x3B);
  // AUTOSAR SWS_CRCLibrary's published example for CRC8 (SAE J1850): 00 00 00 00 -> 0x59,
  // F2 01 83 -> 0x37, 0F AA 00 55 -> 0x79, FF FF FF FF -> 0x74.
  const std::uint8_t a[] = {0x00, 0x00, 0x00, 0x00};
  const std::uint8_t b[] = {0xF2, 0x01, 0x83};
  const std::uint8_t c[] = {0x0F, 0xAA, 0x00, 0x55};
  const std::uint8_t d[] = {0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(crc8_sae_j1850(a, 4), 0x59);
  EXPECT_EQ(crc8_sae_j1850(b, 3), 0x37);
  EXPECT_EQ(crc8_sae_j1850(c, 4), 0x79);
  EXPECT_EQ(crc8_sae_j1850(d, 4), 0x74);
}

TEST(CanCrc, ChainingEqualsConcatenation) {
  const std::uint8_t all[] = {0x00, 0x01, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77};
  const std::uint8_t s = crc8_update(crc8_update(kCrc8Init, all, 2), all + 2, 7);
  EXPECT_EQ(crc8_finish(s), crc8_sae_j1850(all, sizeof(all)));
}

TEST(CanCrc, E2eCoversDataIdLowByteFirstThenPayloadWithoutCrcByte) {
  std::uint8_t frame[8] = {0xAA, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77};
  const std::uint8_t manual[] = {0x00, 0x01, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77};
  EXPECT_EQ(e2e_crc(0x0100, frame, 8), crc8_sae_j1850(manual, sizeof(manual)));
  // byte 0 (the CRC itself) is not covered
  frame[0] = 0x00;
  EXPECT_EQ(e2e_crc(0x0100, frame, 8), crc8_sae_j1850(manual, sizeof(manual)));
  // another data id gives another CRC: frames of one id cannot pass for another
  EXPECT_NE(e2e_crc(0x0101, frame, 8), e2e_crc(0x0100, frame, 8));
  EXPECT_NE(e2e_crc(0x0001, frame, 8), e2e_crc(0x0100, frame, 8));  // byte order matters
}

TEST(CanCrc, DetectsEverySingleBitError) {
  std::uint8_t frame[8] = {0, 0x35, 0x2C, 0x01, 0xF6, 0xFF, 0, 0};
  frame[0] = e2e_crc(0x100, frame, 8);
  for (int byte = 1; byte < 8; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      frame[byte] = static_cast<std::uint8_t>(frame[byte] ^ (1U << bit));
      EXPECT_NE(e2e_crc(0x100, frame, 8), frame[0]) << byte << ":" << bit;
      frame[byte] = static_cast<std::uint8_t>(frame[byte] ^ (1U << bit));
    }
  }
}

// The localization in rviz's 3D view, from the two status topics: a status text that stays legible on any
// background (light text on a dark plate, a fixed size in pixels, in a corner of the view) and the 95 %
// uncertainty of the active localizer's pose (position ellipse and heading wedge, from its covariance).
#pragma once

#ifndef Q_MOC_RUN
#include <OgreMaterial.h>
#include <OgreTexture.h>
#include <ros/ros.h>
#include <rviz/display.h>

#include <QColor>
#include <std_msgs/String.h>

#include <memory>

#include "graph_localizer/LocalizationStatus.h"
#include "graph_localizer/localization_monitor.h"
#endif

namespace Ogre {
class ManualObject;
class Overlay;
class PanelOverlayElement;
class SceneNode;
}  // namespace Ogre

namespace rviz {
class BillboardLine;
class BoolProperty;
class ColorProperty;
class FloatProperty;
class IntProperty;
class RosTopicProperty;
}  // namespace rviz

namespace graph_localizer {

// Text on a dark plate in screen pixels (an Ogre overlay), drawn by Qt into a texture.
class ScreenText {
 public:
  explicit ScreenText(const std::string& name);
  ~ScreenText();
  ScreenText(const ScreenText&) = delete;
  ScreenText& operator=(const ScreenText&) = delete;
  void set(const std::string& text, int font_pixels, int left, int top);
  void setVisible(bool visible);

 private:
  static constexpr int kWidth = 1600, kHeight = 400;  // texture size: the largest plate
 public:
  static const QColor kPlateColour;  // opaque (the rviz test looks for it)

 private:
  Ogre::Overlay* overlay_ = nullptr;
  Ogre::PanelOverlayElement* panel_ = nullptr;
  Ogre::TexturePtr texture_;
  Ogre::MaterialPtr material_;
  std::string text_;
  int font_pixels_ = 0, left_ = -1, top_ = -1;
};

class LocalizationDisplay : public rviz::Display {
  Q_OBJECT
 public:
  LocalizationDisplay();
  ~LocalizationDisplay() override;
  void update(float wall_dt, float ros_dt) override;
  void reset() override;

 protected:
  void onInitialize() override;
  void onEnable() override;
  void onDisable() override;

 private Q_SLOTS:
  void subscribe();

 private:
  void unsubscribe();
  void onStatus(const LocalizationStatus::ConstPtr& msg);
  void drawUncertainty();

  rviz::RosTopicProperty *graph_topic_ = nullptr, *gmcl_topic_ = nullptr;
  rviz::BoolProperty* show_text_ = nullptr;
  rviz::IntProperty* font_pixels_ = nullptr;
  rviz::IntProperty *text_left_ = nullptr, *text_top_ = nullptr;
  rviz::BoolProperty* show_uncertainty_ = nullptr;
  rviz::ColorProperty* color_ = nullptr;
  rviz::FloatProperty* wedge_radius_ = nullptr;

  ros::Subscriber graph_sub_, gmcl_sub_, storey_sub_;
  std::unique_ptr<LocalizationMonitor> monitor_;
  std::string frame_;  // of the active localizer's pose
  std::unique_ptr<ScreenText> text_;
  Ogre::SceneNode* node_ = nullptr;
  Ogre::ManualObject* fill_ = nullptr;
  Ogre::MaterialPtr fill_material_;
  std::unique_ptr<rviz::BillboardLine> outline_;
};

}  // namespace graph_localizer

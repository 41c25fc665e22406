#include "localization_display.h"

#include <OgreHardwarePixelBuffer.h>
#include <OgreManualObject.h>
#include <OgreMaterialManager.h>
#include <OgreSceneManager.h>
#include <OgreSceneNode.h>
#include <OgreTechnique.h>
#include <OgreTextureManager.h>
#include <Overlay/OgreOverlay.h>
#include <Overlay/OgreOverlayManager.h>
#include <Overlay/OgrePanelOverlayElement.h>
#include <rviz/display_context.h>
#include <rviz/frame_manager.h>
#include <rviz/ogre_helpers/billboard_line.h>
#include <rviz/properties/bool_property.h>
#include <rviz/properties/color_property.h>
#include <rviz/properties/float_property.h>
#include <rviz/properties/int_property.h>
#include <rviz/properties/ros_topic_property.h>

#include <QFont>
#include <QFontMetrics>
#include <QImage>
#include <QPainter>
#include <QStringList>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "status_conversion.h"

namespace graph_localizer {

// --- ScreenText ---

const QColor ScreenText::kPlateColour(24, 26, 30);

ScreenText::ScreenText(const std::string& name) {
  texture_ = Ogre::TextureManager::getSingleton().createManual(
      name + "Texture", Ogre::ResourceGroupManager::DEFAULT_RESOURCE_GROUP_NAME, Ogre::TEX_TYPE_2D, kWidth, kHeight, 0,
      Ogre::PF_A8R8G8B8, Ogre::TU_DEFAULT);
  material_ = Ogre::MaterialManager::getSingleton().create(name + "Material",
                                                           Ogre::ResourceGroupManager::DEFAULT_RESOURCE_GROUP_NAME);
  Ogre::Pass* pass = material_->getTechnique(0)->getPass(0);
  pass->setLightingEnabled(false);
  pass->setDepthCheckEnabled(false);
  pass->setDepthWriteEnabled(false);
  pass->setSceneBlending(Ogre::SBT_TRANSPARENT_ALPHA);
  pass->createTextureUnitState(texture_->getName());
  Ogre::OverlayManager& overlays = Ogre::OverlayManager::getSingleton();
  panel_ = static_cast<Ogre::PanelOverlayElement*>(overlays.createOverlayElement("Panel", name + "Panel"));
  panel_->setMetricsMode(Ogre::GMM_PIXELS);
  panel_->setMaterialName(material_->getName());
  overlay_ = overlays.create(name + "Overlay");
  overlay_->add2D(panel_);
  overlay_->setZOrder(500);
}

ScreenText::~ScreenText() {
  Ogre::OverlayManager& overlays = Ogre::OverlayManager::getSingleton();
  overlays.destroyOverlayElement(panel_);
  overlays.destroy(overlay_);
  Ogre::MaterialManager::getSingleton().remove(material_);
  Ogre::TextureManager::getSingleton().remove(texture_);
}

void ScreenText::setVisible(bool visible) {
  if (visible && !text_.empty()) overlay_->show();
  else overlay_->hide();
}

void ScreenText::set(const std::string& text, int font_pixels, int left, int top) {
  if (text == text_ && font_pixels == font_pixels_ && left == left_ && top == top_) return;
  text_ = text, font_pixels_ = font_pixels, left_ = left, top_ = top;
  QFont font("DejaVu Sans Mono");
  font.setStyleHint(QFont::Monospace);
  font.setPixelSize(font_pixels);
  const QFontMetrics metrics(font);
  const QStringList lines = QString::fromStdString(text).split('\n');
  const int pad = std::max(4, font_pixels / 2);
  int width = 0;
  for (const QString& line : lines) width = std::max(width, metrics.horizontalAdvance(line));
  width = std::min(kWidth, width + 2 * pad);
  const int height = std::min(kHeight, static_cast<int>(lines.size()) * metrics.lineSpacing() + 2 * pad);

  // White text on an opaque dark plate: legible whatever is behind it (white map, black walls, SER cells).
  QImage image(kWidth, kHeight, QImage::Format_ARGB32);
  image.fill(Qt::transparent);
  {
    QPainter painter(&image);
    painter.setRenderHint(QPainter::Antialiasing);
    painter.setRenderHint(QPainter::TextAntialiasing);
    painter.setPen(Qt::NoPen);
    painter.setBrush(kPlateColour);
    painter.drawRoundedRect(QRectF(0, 0, width, height), pad, pad);
    painter.setFont(font);
    painter.setPen(QColor(255, 255, 255));
    int y = pad + metrics.ascent();
    for (const QString& line : lines) {
      painter.drawText(pad, y, line);
      y += metrics.lineSpacing();
    }
  }
  // PF_A8R8G8B8 is 0xAARRGGBB per pixel, as QImage::Format_ARGB32: rows copied as they are.
  Ogre::HardwarePixelBufferSharedPtr buffer = texture_->getBuffer();
  buffer->lock(Ogre::HardwareBuffer::HBL_DISCARD);
  const Ogre::PixelBox& box = buffer->getCurrentLock();
  auto* dest = static_cast<uint8_t*>(box.data);
  const size_t row_bytes = box.rowPitch * 4;
  for (int row = 0; row < kHeight; ++row) std::memcpy(dest + row * row_bytes, image.constScanLine(row), kWidth * 4);
  buffer->unlock();

  panel_->setPosition(left, top);
  panel_->setDimensions(width, height);
  panel_->setUV(0.0, 0.0, static_cast<Ogre::Real>(width) / kWidth, static_cast<Ogre::Real>(height) / kHeight);
}

// --- LocalizationDisplay ---

LocalizationDisplay::LocalizationDisplay() {
  graph_topic_ = new rviz::RosTopicProperty("Graph localizer status", "graph_localizer/status",
                                            ros::message_traits::datatype<LocalizationStatus>(),
                                            "graph_localizer/LocalizationStatus of the graph localizer", this,
                                            SLOT(subscribe()));
  gmcl_topic_ = new rviz::RosTopicProperty("GMCL status", "gmcl/status", ros::message_traits::datatype<LocalizationStatus>(),
                                           "graph_localizer/LocalizationStatus of GMCL", this, SLOT(subscribe()));
  show_text_ = new rviz::BoolProperty("Status text", true, "Who publishes map -> odom, each localizer, the last event",
                                      this);
  font_pixels_ = new rviz::IntProperty("Text size (px)", 14, "Fixed on screen, whatever the zoom", this);
  font_pixels_->setMin(8);
  font_pixels_->setMax(40);
  text_left_ = new rviz::IntProperty("Text left (px)", 10, "Distance of the plate from the view's left edge", this);
  text_top_ = new rviz::IntProperty("Text top (px)", 10, "Distance of the plate from the view's top edge", this);
  show_uncertainty_ = new rviz::BoolProperty("95 % uncertainty", true,
                                             "Position ellipse and heading wedge of the active localizer's pose", this);
  color_ = new rviz::ColorProperty("Uncertainty colour", QColor(0, 110, 255), "Outline; the inside is see-through", this);
  wedge_radius_ = new rviz::FloatProperty("Wedge radius (m)", 1.0, "Length of the heading wedge", this);
  wedge_radius_->setMin(0.05);
}

LocalizationDisplay::~LocalizationDisplay() {
  unsubscribe();
  outline_.reset();
  if (fill_) scene_manager_->destroyManualObject(fill_);
  if (fill_material_) Ogre::MaterialManager::getSingleton().remove(fill_material_);
  text_.reset();
}

void LocalizationDisplay::onInitialize() {
  static int count = 0;
  const std::string name = "graph_localizer_LocalizationDisplay" + std::to_string(count++);
  monitor_ = std::make_unique<LocalizationMonitor>();
  text_ = std::make_unique<ScreenText>(name);
  node_ = scene_node_->createChildSceneNode();
  fill_material_ = Ogre::MaterialManager::getSingleton().create(name + "Fill",
                                                                Ogre::ResourceGroupManager::DEFAULT_RESOURCE_GROUP_NAME);
  Ogre::Pass* pass = fill_material_->getTechnique(0)->getPass(0);
  pass->setLightingEnabled(false);
  pass->setSceneBlending(Ogre::SBT_TRANSPARENT_ALPHA);
  pass->setDepthWriteEnabled(false);
  pass->setCullingMode(Ogre::CULL_NONE);
  pass->setVertexColourTracking(Ogre::TVC_DIFFUSE);
  fill_ = scene_manager_->createManualObject(name + "Region");
  fill_->setDynamic(true);
  node_->attachObject(fill_);
  outline_ = std::make_unique<rviz::BillboardLine>(scene_manager_, node_);
  outline_->setLineWidth(0.03);
  ROS_INFO("localization display: status text and 95 %% uncertainty from %s and %s",
           graph_topic_->getTopicStd().c_str(), gmcl_topic_->getTopicStd().c_str());
}

void LocalizationDisplay::onEnable() {
  subscribe();
  node_->setVisible(true);
}

void LocalizationDisplay::onDisable() {
  unsubscribe();
  node_->setVisible(false);
  text_->setVisible(false);
}

void LocalizationDisplay::reset() {
  rviz::Display::reset();
  monitor_ = std::make_unique<LocalizationMonitor>();
  fill_->clear();
  outline_->clear();
  text_->setVisible(false);
}

void LocalizationDisplay::subscribe() {
  unsubscribe();
  if (!isEnabled()) return;
  try {
    graph_sub_ = update_nh_.subscribe(graph_topic_->getTopicStd(), 20, &LocalizationDisplay::onStatus, this);
    gmcl_sub_ = update_nh_.subscribe(gmcl_topic_->getTopicStd(), 20, &LocalizationDisplay::onStatus, this);
    storey_sub_ = update_nh_.subscribe<std_msgs::String>(
        "storey", 2, [this](const std_msgs::String::ConstPtr& msg) { monitor_->setStorey(msg->data); });
    setStatus(rviz::StatusProperty::Ok, "Topics", "subscribed");
  } catch (const ros::Exception& e) {
    setStatus(rviz::StatusProperty::Error, "Topics", QString("cannot subscribe: ") + e.what());
  }
}

void LocalizationDisplay::unsubscribe() {
  graph_sub_.shutdown();
  gmcl_sub_.shutdown();
  storey_sub_.shutdown();
}

void LocalizationDisplay::onStatus(const LocalizationStatus::ConstPtr& msg) {
  monitor_->addReport(toStatusReport(*msg));
  if (msg->publishing_tf) frame_ = msg->header.frame_id.empty() ? "map" : msg->header.frame_id;
}

void LocalizationDisplay::update(float, float) {
  text_->set(monitor_->overlayText(ros::Time::now().toSec()), font_pixels_->getInt(), text_left_->getInt(),
             text_top_->getInt());
  text_->setVisible(show_text_->getBool());
  drawUncertainty();
}

void LocalizationDisplay::drawUncertainty() {
  fill_->clear();
  outline_->clear();
  const UncertaintyRegion u = monitor_->activeUncertainty();
  if (!show_uncertainty_->getBool() || !u.valid) {
    setStatus(rviz::StatusProperty::Ok, "Uncertainty", u.valid ? "hidden" : "no active localizer with a covariance");
    return;
  }
  Ogre::Vector3 position;
  Ogre::Quaternion orientation;
  if (!context_->getFrameManager()->getTransform(frame_, ros::Time(0), position, orientation)) {
    setStatus(rviz::StatusProperty::Warn, "Uncertainty",
              QString::fromStdString("no transform from " + frame_ + " to " + fixed_frame_.toStdString()));
    return;
  }
  setStatus(rviz::StatusProperty::Ok, "Uncertainty", QString::fromStdString("of " + u.localizer));
  node_->setPosition(position);
  node_->setOrientation(orientation);

  const QColor qc = color_->getColor();
  const Ogre::ColourValue line(qc.redF(), qc.greenF(), qc.blueF(), 1.0f);
  const Ogre::ColourValue inside(qc.redF(), qc.greenF(), qc.blueF(), 0.22f);
  constexpr double kZ = 0.04;  // just above the map and the SER cells
  constexpr int kSegments = 64;
  const Ogre::Vector3 centre(u.x, u.y, kZ);
  auto ellipse = [&](int i) {
    const double t = 2.0 * M_PI * i / kSegments;
    const double ex = u.major * std::cos(t), ey = u.minor * std::sin(t);
    return Ogre::Vector3(u.x + ex * std::cos(u.angle) - ey * std::sin(u.angle),
                         u.y + ex * std::sin(u.angle) + ey * std::cos(u.angle), kZ);
  };
  const double radius = wedge_radius_->getFloat();
  auto arc = [&](int i) {
    const double t = u.yaw - u.yaw_half_width + 2.0 * u.yaw_half_width * i / kSegments;
    return Ogre::Vector3(u.x + radius * std::cos(t), u.y + radius * std::sin(t), kZ);
  };

  fill_->begin(fill_material_->getName(), Ogre::RenderOperation::OT_TRIANGLE_LIST,
               Ogre::ResourceGroupManager::DEFAULT_RESOURCE_GROUP_NAME);
  for (int i = 0; i < kSegments; ++i)
    for (const Ogre::Vector3& p : {centre, ellipse(i), ellipse(i + 1)}) {
      fill_->position(p);
      fill_->colour(inside);
    }
  for (int i = 0; i < kSegments; ++i)
    for (const Ogre::Vector3& p : {centre, arc(i), arc(i + 1)}) {
      fill_->position(p);
      fill_->colour(inside);
    }
  fill_->end();

  // Outlines: the ellipse; the wedge's two edges and arc; the heading itself.
  outline_->setNumLines(3);
  outline_->setMaxPointsPerLine(kSegments + 3);
  for (int i = 0; i <= kSegments; ++i) outline_->addPoint(ellipse(i), line);
  outline_->newLine();
  outline_->addPoint(centre, line);
  for (int i = 0; i <= kSegments; ++i) outline_->addPoint(arc(i), line);
  outline_->addPoint(centre, line);
  outline_->newLine();
  outline_->addPoint(centre, line);
  outline_->addPoint(Ogre::Vector3(u.x + radius * std::cos(u.yaw), u.y + radius * std::sin(u.yaw), kZ), line);
}

}  // namespace graph_localizer

#include <pluginlib/class_list_macros.hpp>
PLUGINLIB_EXPORT_CLASS(graph_localizer::LocalizationDisplay, rviz::Display)
